"""The public Python API: the README's example runs as written and gives the command line's numbers."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import dlcc

README = Path(__file__).resolve().parents[1] / "README.md"


def _readme_example() -> str:
    section = README.read_text().split("## Python API", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.mark.slow
def test_readme_example_runs_and_matches_the_study(capsys):
    code = _readme_example()
    assert len(code.strip().splitlines()) <= 12  # "a ten-line example"
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - the project's own README
    out = capsys.readouterr().out
    assert re.search(r"peak tip deviation \d+\.\d\d mm, status completed", out)
    study = namespace["study"]
    assert isinstance(study, dlcc.StudyResult) and isinstance(namespace["run"], dlcc.SimulationResult)
    assert study.status == "ok" and study.exact.status == "found"
    assert f"exact {study.exact.payload_kg:.3f} kg" in out
    # the converged case-1 capacity under the paper's controller (1.031 kg at the paper's one element per link)
    assert study.exact.payload_kg == pytest.approx(1.034, abs=0.005)


def test_every_public_name_is_the_function_or_class_even_after_every_submodule_is_imported():
    """A submodule named like an API name would shadow it once imported (``dlcc.simulate`` once did)."""
    import importlib
    import inspect
    import pkgutil

    for info in pkgutil.walk_packages(dlcc.__path__, "dlcc."):
        importlib.import_module(info.name)
    for name in dlcc.__all__:
        value = getattr(dlcc, name)
        assert not inspect.ismodule(value), f"dlcc.{name} is a module"
        if name != "__version__":
            assert callable(value), name
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        dlcc.nope  # noqa: B018
    assert set(dir(dlcc)) == set(dlcc.__all__)
