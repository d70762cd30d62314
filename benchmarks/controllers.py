"""Robustness table of every controller on the shipped cases (issue 12, point 3), as markdown on stdout.

The same tables as the controllers section of ``docs/reproduction.md``
(:mod:`mujoco_sim.controller_study`), for a quick look at a few cases:

    python benchmarks/controllers.py [--cases case1 case2 case3] [--plant 8] [--plant-cutoff 1000] [--duration S]
        [--no-mujoco-dlcc]
"""

from __future__ import annotations

import argparse
import sys
import time

from dlcc.case import load_case
from mujoco_sim.controller_study import PLANT_CUTOFF_HZ, PLANT_ELEMENTS, controller_markdown, controller_study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["case1", "case2", "case3"])
    ap.add_argument("--plant", type=int, default=PLANT_ELEMENTS, help="elements per link of the finer plant")
    ap.add_argument("--plant-cutoff", type=float, default=PLANT_CUTOFF_HZ,
                    help="component-mode cut-off of the finer plant [Hz] (inf: the full mesh)")
    ap.add_argument("--duration", type=float, default=None, help="shorten every case [s]")
    ap.add_argument("--no-mujoco-dlcc", action="store_true", help="skip the DLCC procedure on MuJoCo")
    args = ap.parse_args()
    rows = []
    for name in args.cases:
        case, text = load_case(name)
        if args.duration:
            case = case.model_copy(update={"path": case.path.model_copy(update={"duration_s": args.duration})})
        t0 = time.perf_counter()
        rows += controller_study(case, text, args.plant, args.plant_cutoff, mujoco_dlcc=not args.no_mujoco_dlcc,
                                 progress=lambda msg, t0=t0: print(f"{time.perf_counter() - t0:6.0f} s  {msg}",
                                                                   file=sys.stderr, flush=True))
    print("\n".join(controller_markdown(rows, args.plant, plant_cutoff_hz=args.plant_cutoff)))


if __name__ == "__main__":
    main()
