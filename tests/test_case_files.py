"""Case files: the shipped ones load; bad ones give one message naming the field and value."""

from __future__ import annotations

import copy

import pytest

from dlcc.case import load_case, parse_case
from dlcc.errors import CaseFileError
from tests.cases import case_dict


@pytest.mark.parametrize("name", ["case1", "case2", "case3"])
def test_shipped_cases_load(name):
    case, text = load_case(name)
    assert case.name == name and "[[links]]" in text


def _bad(mutate) -> str:
    data = copy.deepcopy(case_dict("case1"))
    mutate(data)
    with pytest.raises(CaseFileError) as err:
        parse_case(data, "'bad.toml'")
    return str(err.value)


def test_missing_field_is_named():
    msg = _bad(lambda d: d["links"][1].pop("area_moment_m4"))
    assert "links[1].area_moment_m4" in msg and "Field required" in msg


def test_invalid_value_is_named_with_the_value():
    msg = _bad(lambda d: d["links"][0].update(length_m=-1.2))
    assert "links[0].length_m" in msg and "greater than 0" in msg and "-1.2" in msg


def test_unknown_key_is_rejected():
    msg = _bad(lambda d: d["dlcc"].update(acuracy_bound_m=0.01))
    assert "dlcc.acuracy_bound_m" in msg and "Extra inputs" in msg


def test_bad_path_function_type():
    msg = _bad(lambda d: d["path"]["end_effector"].update(y={"type": "spline", "points": [1, 2]}))
    assert "path.end_effector" in msg and "'polynomial', 'sinusoid' or 'sum'" in msg


def test_end_effector_path_needs_two_links():
    msg = _bad(lambda d: d["links"].append(copy.deepcopy(d["links"][0])))
    assert "needs exactly 2 links" in msg


def test_toml_syntax_error_and_missing_file(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text("name = 'x'\n[links\n")
    with pytest.raises(CaseFileError, match="is not valid TOML"):
        load_case(f)
    with pytest.raises(CaseFileError, match="does not exist"):
        load_case(tmp_path / "nope.toml")
    with pytest.raises(CaseFileError, match="give a .toml path or one of: case1, case2, case3"):
        load_case("case9")


@pytest.mark.parametrize("value", [float("inf"), float("-inf"), float("nan")])
def test_non_finite_numbers_are_refused_by_the_schema(value):
    """inf / nan would otherwise reach the model as overflows or a 'singular configuration' naming no field."""
    msg = _bad(lambda d: d["links"][0].update(length_m=value))
    assert "links[0].length_m" in msg and "finite number" in msg
    msg = _bad(lambda d: d.update(control={"type": "joint_pd", "bandwidth_hz": value}))
    assert "control.bandwidth_hz" in msg and "finite number" in msg


@pytest.mark.parametrize(("edit", "field", "says"), [
    (lambda d: d["links"][0].update(length_m=True), "links[0].length_m", "must be a number, not true"),
    (lambda d: d["links"][0].update(length_m="1.2"), "links[0].length_m", "must be a number, not the text '1.2'"),
    (lambda d: d["links"][0].update(n_elements=True), "links[0].n_elements", "must be a number, not true"),
    (lambda d: d["path"]["end_effector"]["x"].update(coefficients=[True, 0.0]), "coefficients", "not true"),
    (lambda d: d.update(control={"type": "joint_pd", "bandwidth_hz": False}), "control.bandwidth_hz", "not false"),
])
def test_a_boolean_or_text_where_a_number_belongs_is_refused(edit, field, says):
    """pydantic's lax mode would read true as 1.0 and "1.2" as 1.2 (a link of length true ran as 1 m)."""
    msg = _bad(edit)
    assert field in msg and says in msg


def test_a_speed_profile_that_starts_after_the_path_ends_is_refused():
    """case 2's segment starting at 100 s of a 3.25 s path: the tip never moved and C came out 324, status ok."""
    data = case_dict("case2")
    data["path"]["end_effector"]["profile"]["start_s"] = 100.0
    with pytest.raises(CaseFileError, match=r"path.end_effector.profile.start_s = 100 s is not before the path's end"):
        parse_case(data)
    data["path"]["end_effector"]["profile"]["start_s"] = 3.0  # starts within, cut off with the path: allowed
    parse_case(data)


@pytest.mark.parametrize(("edit", "says"), [
    (lambda d: d.setdefault("simulation", {}).update(output_step_s=10.0), "fewer than 10"),
    (lambda d: d.setdefault("simulation", {}).update(output_step_s=1e-12), "more than 1,000,000"),
    (lambda d: d.setdefault("simulation", {}).update(rtol=10.0), "simulation.rtol"),
    (lambda d: d.setdefault("simulation", {}).update(atol=1e10), "simulation.atol"),
    (lambda d: d["dlcc"].update(search_tolerance_kg=1e-300), "dlcc.search_tolerance_kg"),
    (lambda d: d["dlcc"].update(search_tolerance_kg=2e3), "must be below search_max_kg = 1000 kg"),
])
def test_settings_that_cannot_give_a_meaningful_run_are_refused(edit, says):
    """Two output samples (C from 2 instants), 2e12 (a memory error), rtol 10 (peaks 15x off), atol 1e10 (the links'
    millimetres unresolved: it diverged, blamed on the model), a tolerance below rounding (the search's bracket cannot
    shrink) or above the search's limit (no scan): each ran once."""
    assert says in _bad(edit)


def test_a_table_without_its_type_says_it_needs_one():
    """pydantic's own words were "Unable to extract tag using discriminator 'type'"."""
    msg = _bad(lambda d: d["path"]["base"].pop("type"))
    assert "field path.base: needs a `type`, which says what kind of table it is" in msg


def test_an_initial_payload_too_light_to_load_the_arm_is_named():
    """1e-20 kg changes no torque or deviation (C = +inf, which crashed the summary and hung the search)."""
    from dlcc.problem import build_problem
    from dlcc.study import run_study

    data = case_dict("case1")
    data["path"]["duration_s"] = 0.1
    data["dlcc"]["initial_payload_kg"] = 1e-20
    with pytest.raises(CaseFileError, match="initial_payload_kg = 1e-20 kg sets no limit: it does not raise the peak"):
        run_study(build_problem(parse_case(data)), exact=True)


@pytest.mark.parametrize("name", ["../../escaped", "/tmp/x", "a/b", "", ".hidden", "x" * 101])
def test_a_name_that_is_not_a_plain_folder_name_is_refused(name):
    msg = _bad(lambda d: d.update(name=name))
    assert "field name: must be a plain name" in msg


def test_a_folder_given_as_a_case_file_is_named_a_folder(tmp_path, monkeypatch):
    with pytest.raises(CaseFileError, match="is a folder, not a case file"):
        load_case(str(tmp_path))
    monkeypatch.chdir(tmp_path)  # where `dlcc run` left out/case1: the shipped name still means the shipped case
    (tmp_path / "case1").mkdir()
    assert load_case("case1")[0].name == "case1"


def test_files_that_are_not_a_case_are_named(tmp_path):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(CaseFileError, match="is not a UTF-8 text file"):
        load_case(binary)
    empty = tmp_path / "empty.toml"
    empty.write_text("# only a comment\n")
    with pytest.raises(CaseFileError, match="is empty"):
        load_case(empty)
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * 1_000_000)
    with pytest.raises(CaseFileError, match="more than a case file can be"):
        load_case(big)


def test_overrides_are_checked_by_the_schema_and_name_the_field():
    from dlcc.case import load_case, with_overrides

    case, _ = load_case("case1")
    assert with_overrides(case) is case
    eight = with_overrides(case, n_elements=8, component_cutoff_hz=1000.0)
    assert [lk.n_elements for lk in eight.links] == [8, 8] and eight.simulation.component_cutoff_hz == 1000.0
    assert with_overrides(eight, component_cutoff_hz=float("inf")).simulation.component_cutoff_hz is None
    with pytest.raises(CaseFileError, match=r"^case1 with n_elements = 65: links\[\*\]\.n_elements: .*less than or "
                                            r"equal to 64 \(got 65\)$"):
        with_overrides(case, n_elements=65)
    with pytest.raises(CaseFileError, match=r"simulation\.component_cutoff_hz: Input should be a finite number"):
        with_overrides(case, component_cutoff_hz=float("nan"))
