"""The package as installed: bundled files by name, the `vehicles` and `check` commands, the
command line's behaviour on a closed pipe and `--version` (issue 16)."""

import re
import subprocess
import sys
import tomllib
from fnmatch import fnmatch

import pytest

from conftest import ROOT, VEHICLES
from gnc_slosh import __version__, load_vehicle
from gnc_slosh.cli import main
from gnc_slosh.description import load_controller
from gnc_slosh.description.bundled import bundled_dir, bundled_files, bundled_path, resolve
from gnc_slosh.errors import InputError


def test_bundled_files_are_package_data_and_the_checkout_links_to_them():
    files = bundled_files()
    kinds = {f.name: f.kind for f in files}
    assert kinds == {"demonstrator": "vehicle", "expendable": "vehicle",
                     "demonstrator_controller": "controller",
                     "demonstrator_hinf_controller": "controller",
                     "expendable_controller": "controller",
                     "expendable_tuned_controller": "controller",
                     "expendable_nominal_tuned_controller": "controller",
                     "demonstrator_dispersions": "dispersions",
                     "expendable_dispersions": "dispersions",
                     "expendable_bending_dispersions": "dispersions",
                     "demonstrator_trajectory": "trajectory",
                     "expendable_trajectory": "trajectory",
                     "demonstrator_requirements": "requirements",
                     "expendable_requirements": "requirements",
                     "expendable_nominal_requirements": "requirements",
                     "demonstrator_gust_scenario": "scenario",
                     "expendable_gust_scenario": "scenario",
                     "expendable_design_wind_scenario": "scenario",
                     "demonstrator_design_wind_scenario": "scenario",
                     "demonstrator_flight_dispersions": "dispersions",
                     "greensite": "vehicle", "greensite_controller": "controller",
                     "greensite_gust_scenario": "scenario"}
    assert bundled_dir() == ROOT / "gnc_slosh" / "data" / "vehicles"
    # every bundled file (and the data they cite) is matched by the wheel's package-data globs
    globs = tomllib.loads((ROOT / "pyproject.toml").read_text())[
        "tool"]["setuptools"]["package-data"]["gnc_slosh"]
    for p in (ROOT / "gnc_slosh" / "data").rglob("*"):
        if p.is_file():
            rel = p.relative_to(ROOT / "gnc_slosh").as_posix()
            assert any(fnmatch(rel, g) for g in globs), rel
    # the repository's vehicles/ folder points at the same files (one copy, no drift)
    for f in files:
        assert (VEHICLES / f.path.name).resolve() == f.path.resolve()


def test_names_resolve_to_bundled_files_and_existing_files_win(tmp_path, monkeypatch):
    assert bundled_path("demonstrator") == bundled_dir() / "demonstrator.toml"
    assert bundled_path("expendable_trajectory.csv", "trajectory").suffix == ".csv"
    assert load_vehicle(resolve("demonstrator", "vehicle")).name.startswith("DEMO-1")
    assert load_controller(resolve("demonstrator_hinf_controller", "controller")).gains.time.size
    with pytest.raises(InputError, match="did you mean 'demonstrator'"):
        resolve("demonstrater", "vehicle")
    with pytest.raises(InputError, match="no bundled controller"):
        resolve("demonstrator", "controller")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "demonstrator").write_text("a local file")
    assert resolve("demonstrator", "vehicle") == tmp_path.joinpath("demonstrator").relative_to(
        tmp_path)
    assert resolve("sub/demonstrator.toml", "vehicle").as_posix() == "sub/demonstrator.toml"
    assert resolve(None, "trajectory") is None


def test_danger_zone_by_name_from_an_empty_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["danger-zone", "demonstrator", "--out", "out", "--quiet"]) == 0
    for f in ("danger_zone.png", "danger_zone.csv", "danger_zone.json", "report.md"):
        assert (tmp_path / "out" / f).stat().st_size > 0


def test_vehicles_command_lists_name_file_and_provenance(capsys):
    assert main(["vehicles"]) == 0
    out = capsys.readouterr().out
    for name in ("demonstrator", "expendable", "demonstrator_hinf_controller",
                 "expendable_trajectory"):
        assert f"  {name} " in out
    assert "demonstrator.toml" in out and "Falcon 9 CRS-11 webcast" in out
    assert main(["vehicles", "--kind", "controller"]) == 0
    out = capsys.readouterr().out
    assert "demonstrator_controller" in out and "expendable.toml" not in out


@pytest.mark.parametrize("name", ["demonstrator", "expendable"])
def test_check_summarises_a_bundled_vehicle(name, capsys):
    assert main(["check", name]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].endswith(f"{name}.toml: OK")
    for part in ("mass budget", "lift-off", "burn-out", "propellant LOX", "fill at lift-off",
                 "LOX_1", "omega [rad/s]", "freezes at", "CG travel"):
        assert part in out
    v = load_vehicle(bundled_path(name))
    dry = f"{v.structure.mass:.1f}"
    assert dry in out


def test_check_reports_when_a_mode_freezes(demo_copy, capsys):
    text = demo_copy.read_text().replace('length = 13.5', 'length = 13.5\nmin_fill_ratio = 2.0')
    demo_copy.write_text(text)
    assert main(["check", str(demo_copy)]) == 0
    out = capsys.readouterr().out
    assert "t = " in out.split("freezes at", 1)[1]


@pytest.mark.parametrize("edit, field, value", [
    (("radius = 0.53", "radius = -0.53"), "tanks[LOX].radius", "-0.53"),
    (("barrel_length", "barel_length"), "tanks[LOX].barel_length", "barel_length"),
    (("max_deflection = 0.1222", 'max_deflection = "7 deg"'), "engine.max_deflection", "'7 deg'"),
    (("[engine]", "[engine"), "", ""),
])
def test_check_rejects_a_broken_file_in_one_line(demo_copy, capsys, edit, field, value):
    text = demo_copy.read_text()
    assert edit[0] in text
    demo_copy.write_text(text.replace(edit[0], edit[1], 1))
    assert main(["check", str(demo_copy)]) == 2
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and cap.out == ""
    assert str(demo_copy) in err
    if field:
        assert f"field '{field}'" in err and value in err
    else:   # a syntax error: where it is (issue 30)
        assert re.search(r", line \d+, column \d+: TOML syntax error", err), err


def test_check_rejects_a_broken_trajectory(demo_copy, capsys):
    traj = demo_copy.parent / "demonstrator_trajectory.csv"
    traj.write_text(traj.read_text().replace("thrust [N]", "thrust [lbf]", 1))
    assert main(["check", str(demo_copy)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(traj) in err and "'lbf'" in err


def _cli(*args, **kw):
    return [sys.executable, "-m", "gnc_slosh.cli", *args]


def test_properties_into_a_closed_pipe_exits_0_quietly():
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    prod = subprocess.Popen(_cli("properties", "expendable", "--step", "0.01"), cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    head = subprocess.run(["head", "-1"], stdin=prod.stdout, capture_output=True, text=True)
    prod.stdout.close()
    err = prod.stderr.read().decode()
    assert prod.wait(timeout=120) == 0, err
    assert err == "" and head.stdout.startswith("# XS-1")


def test_version():
    out = subprocess.run(_cli("--version"), cwd=ROOT, capture_output=True, text=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0 and out.stdout.strip() == f"gnc-slosh {__version__}"


def test_docstring_examples_run():
    import doctest

    import gnc_slosh.description.bundled
    import gnc_slosh.description.schema
    for mod in (gnc_slosh.description.bundled, gnc_slosh.description.schema):
        res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert res.attempted > 0 and res.failed == 0, mod.__name__
