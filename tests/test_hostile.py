"""Issue 18: hostile input -- no traceback, no runaway allocation, no hang, no silent NaN.

One test (or more) per row of the issue's table, plus the systematic items: defensive file
reading, the command line's exit codes (2 for input errors, 3 for internal errors, the
traceback only with --debug) and atomic report output.  Closed-loop stability from the state
space (row 8, item 4) is tested with the margin engine.
"""

import dataclasses
import os
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from gnc_slosh import cli
from gnc_slosh.description import load_controller, load_vehicle
from gnc_slosh.errors import GncSloshError, InputError, SolverError

ROOT = Path(__file__).resolve().parents[1]
VEHICLES = ROOT / "vehicles"
DEMO = VEHICLES / "demonstrator.toml"
DEMO_CTRL = VEHICLES / "demonstrator_controller.toml"


def run_cli(argv, capsys):
    """``gnc-slosh argv`` in process: (exit status, stdout, stderr)."""
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exc:   # argparse usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, err, *needles):
    assert code == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("gnc-slosh: error")]
    assert len(lines) == 1, err
    for n in needles:
        assert n in lines[0], lines[0]


def edited(demo_copy, old, new, name="edited.toml"):
    text = demo_copy.read_text()
    assert old in text
    path = demo_copy.parent / name
    path.write_text(text.replace(old, new, 1))
    return path


def trajectory_with(demo_copy, column, value, name="edited.csv"):
    lines = (demo_copy.parent / "demonstrator_trajectory.csv").read_text().splitlines()
    head = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    cols = lines[head].split(",")
    j = next(k for k, c in enumerate(cols) if c.startswith(column))
    for i in range(head + 1, len(lines)):
        cells = lines[i].split(",")
        cells[j] = value
        lines[i] = ",".join(cells)
    path = demo_copy.parent / name
    path.write_text("\n".join(lines) + "\n")
    return path


# --- row 1: binary files ---------------------------------------------------------------------

def test_binary_vehicle_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "vehicle.toml"
    path.write_bytes(bytes(range(256)) * 8)
    code, _, err = run_cli(["danger-zone", path, "--out", tmp_path / "out", "--quiet"], capsys)
    assert_one_line_error(code, err, str(path), "binary")
    assert not (tmp_path / "out").exists()


def test_binary_controller_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "ctrl.toml"
    path.write_bytes(b"\xc1\xff\x00\x01" * 100)
    code, _, err = run_cli(["margins", DEMO, "--controller", path, "--out", tmp_path / "o"],
                           capsys)
    assert_one_line_error(code, err, str(path), "binary")


def test_non_utf8_text_names_the_byte(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes("name = \"Fus\u00e9e\"\n".encode("latin-1"))
    with pytest.raises(InputError, match="not UTF-8"):
        load_vehicle(path)


# --- row 2: huge stations, radii, masses -----------------------------------------------------

@pytest.mark.parametrize("old, new, field", [
    ("radius = 0.53", "radius = 1e300", "tanks[LOX].radius"),
    ("station_cg = 5.9", "station_cg = 1e300", "structure.station_cg"),
    ("bottom_station = 7.6", "bottom_station = -2e4", "tanks[LOX].bottom_station"),
    ("mass = 1480.0", "mass = 1e300", "structure.mass"),
    ("inertia = 2.4e4", "inertia = 1e200", "structure.inertia"),
    ("gimbal_station = 1.2", "gimbal_station = 1e300", "engine.gimbal_station"),
])
def test_huge_vehicle_values_name_field_and_range(demo_copy, capsys, old, new, field):
    path = edited(demo_copy, old, new)
    code, _, err = run_cli(["properties", path], capsys)
    assert_one_line_error(code, err, field, "must be within")


def test_bounds_apply_to_the_replace_path_too():
    v = load_vehicle(DEMO)
    with pytest.raises(InputError, match="radius.*must be within"):
        dataclasses.replace(v.tanks[0], radius=1e300)
    with pytest.raises(InputError, match="station_cg.*must be within"):
        dataclasses.replace(v.structure, station_cg=-1e5)


# --- row 3: a trajectory with huge values ----------------------------------------------------

@pytest.mark.parametrize("column, value", [
    ("thrust", "1e300"), ("dynamic_pressure", "1e300"), ("airspeed", "1e300"),
    ("altitude", "1e300"), ("mach", "1e300"), ("propellant_mass:LOX", "1e300"),
])
def test_huge_trajectory_values_name_the_column(demo_copy, capsys, column, value):
    traj = trajectory_with(demo_copy, column, value)
    code, _, err = run_cli(["properties", demo_copy, "--trajectory", traj], capsys)
    assert_one_line_error(code, err, column, "must be within")


def test_large_but_bounded_trajectory_is_finite(demo_copy):
    from gnc_slosh.properties import frozen_time_properties
    traj = trajectory_with(demo_copy, "thrust", "9e9")
    p = frozen_time_properties(load_vehicle(demo_copy, trajectory=traj))
    assert np.all(np.isfinite(p.accel)) and np.all(np.isfinite(p.slosh_omega))


# --- row 4: --modes 100000 ------------------------------------------------------------------

def test_modes_bound_checked_before_any_work(tmp_path, capsys):
    t0 = time.perf_counter()
    code, _, err = run_cli(["danger-zone", DEMO, "--modes", "100000", "--out", tmp_path / "o",
                            "--quiet"], capsys)
    assert_one_line_error(code, err, "n_modes", "100000", "<= 20")
    assert time.perf_counter() - t0 < 10
    assert not (tmp_path / "o").exists()


def test_with_modes_rejects_non_integers():
    from gnc_slosh.analysis.danger_zone import with_modes
    v = load_vehicle(DEMO)
    for bad in (np.inf, -np.inf, np.nan, 2.5, 0, 21, "3"):
        with pytest.raises(InputError, match="n_modes"):
            with_modes(v, bad)


# --- row 5: properties --step 1e-9 ----------------------------------------------------------

@pytest.mark.parametrize("step, needle", [("1e-9", "limit is 1000000"), ("nan", "NaN"),
                                          ("-1", "positive"), ("inf", "finite")])
def test_properties_step_bounded(capsys, step, needle):
    t0 = time.perf_counter()
    code, _, err = run_cli(["properties", DEMO, "--step", step], capsys)
    assert_one_line_error(code, err, "--step", needle)
    assert time.perf_counter() - t0 < 10


# --- row 6: a tank outside the vehicle; the gimbal at the CG ---------------------------------

def test_tank_outside_the_vehicle_warns(demo_copy):
    path = edited(demo_copy, "bottom_station = 7.6", "bottom_station = 70.6")
    with pytest.warns(UserWarning, match=r"tank 'LOX' at \[70.6, 72.4\] m lies outside"):
        load_vehicle(path)


def test_gimbal_at_the_cg_warns_percussion_undefined(demo_copy):
    from gnc_slosh.analysis.danger_zone import _warn_zero_lever_arm
    from gnc_slosh.properties import frozen_time_properties
    v = load_vehicle(demo_copy)
    p = frozen_time_properties(v)
    x0 = float(p.x_cg[0])
    v0 = dataclasses.replace(v, engine=dataclasses.replace(v.engine, gimbal_station=x0))
    p0 = frozen_time_properties(v0)
    with pytest.warns(UserWarning, match="zero lever arm.*centre of percussion.*undefined"):
        _warn_zero_lever_arm(p0, "tvc")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_zero_lever_arm(p, "tvc")   # the real vehicle: no warning


@pytest.mark.slow
def test_gimbal_at_the_cg_warns_in_danger_zone(demo_copy):
    from gnc_slosh import danger_zone
    path = edited(demo_copy, "gimbal_station = 1.2", "gimbal_station = 6.8278")
    with pytest.warns(UserWarning, match="zero lever arm"):
        danger_zone(load_vehicle(path))


# --- row 7: hinfsyn_lmi bounded time ---------------------------------------------------------

def _random_plant(n, seed=0):
    import control
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 1.0) * np.eye(n)
    B = rng.standard_normal((n, 3))
    C = rng.standard_normal((3, n))
    D = np.zeros((3, 3))
    D[0, 2] = D[2, 0] = 1.0
    return control.ss(A, B, C, D)


def test_hinfsyn_lmi_time_budget_raises_solver_error():
    from gnc_slosh.synthesis import hinfsyn_lmi
    t0 = time.perf_counter()
    with pytest.raises(SolverError, match="time budget"):
        hinfsyn_lmi(_random_plant(20), nmeas=1, ncon=1, time_limit=1e-6)
    assert time.perf_counter() - t0 < 30


def test_hinfsyn_lmi_rejects_oversized_plants_before_work():
    from gnc_slosh.synthesis import hinfsyn_lmi
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="at most 40 states"):
        hinfsyn_lmi(_random_plant(41), nmeas=1, ncon=1)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(InputError, match="time_limit"):
            hinfsyn_lmi(_random_plant(2), nmeas=1, ncon=1, time_limit=bad)
    assert time.perf_counter() - t0 < 10


@pytest.mark.slow
def test_hinfsyn_lmi_20_states_within_budget():
    from gnc_slosh.synthesis import hinfsyn_lmi
    t0 = time.perf_counter()
    try:
        r = hinfsyn_lmi(_random_plant(20), nmeas=1, ncon=1, time_limit=30.0)
        assert np.isfinite(r.gamma)
    except SolverError as exc:
        assert "time budget" in str(exc)
    assert time.perf_counter() - t0 < 90   # budget plus problem set-up and reconstruction


# --- row 9: n_modes, oversample = +-inf ------------------------------------------------------

@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan, 1e300, 2.5, True])
def test_counts_infinite_are_input_errors(bad):
    from gnc_slosh.slosh import Sphere, axisymmetric_slosh, bessel_roots, cylinder_slosh
    with pytest.raises(InputError, match="n_modes"):
        cylinder_slosh(0.5, 1.0, 9.81, 100.0, n_modes=bad)
    with pytest.raises(InputError, match="n_modes"):
        axisymmetric_slosh(Sphere(1.0), 1.0, 9.81, 100.0, n_modes=bad)
    with pytest.raises(InputError, match="n_modes"):
        bessel_roots(bad)


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan, 10**9, 0, 1.5])
def test_oversample_infinite_is_input_error(bad):
    from gnc_slosh import danger_zone
    v = load_vehicle(DEMO)
    with pytest.raises(InputError, match="oversample"):
        danger_zone(v, oversample=bad)


# --- row 10: silent NaN/inf ------------------------------------------------------------------

@pytest.mark.parametrize("omega", [np.nan, np.inf, -np.inf, [1.0, np.nan]])
def test_delay_frequency_response_rejects_non_finite(omega):
    from gnc_slosh.models import delay_frequency_response
    with pytest.raises(InputError, match="omega"):
        delay_frequency_response(0.02, omega)


def test_effective_liquid_mass_rejects_infinite_liquid():
    from gnc_slosh.hydroelastic import effective_liquid_mass
    for m_bar in (np.inf, np.nan, -1.0):
        with pytest.raises(InputError, match="m_bar"):
            effective_liquid_mass(1.0, m_bar, "free-floating")
    with pytest.raises(InputError, match="M_bar"):
        effective_liquid_mass(np.nan, 1.0, "free-floating")
    with pytest.raises(InputError, match="formulation"):
        effective_liquid_mass(1.0, 1.0, "nope")


def test_infinite_root_mass_is_the_documented_cantilever_limit():
    """M_bar = inf is not silent garbage: it is the cantilever limit of Chiba et al. (2014),
    Table A1 (tests/test_hydroelastic_beam.py); every result is finite."""
    from gnc_slosh.hydroelastic import HydroelasticModel, mass_free_roots
    np.testing.assert_allclose(mass_free_roots(np.inf, 2), [1.8751040687, 4.6940911330],
                               rtol=1e-9)
    m = HydroelasticModel(np.inf, 1.0, 1.0)
    for name in ("frequencies", "beam_coefficients", "rigid_translation", "body_displacement",
                 "tip_displacement", "liquid_displacement"):
        assert np.all(np.isfinite(getattr(m, name))), name
    for bad in (np.nan, -np.inf, -1.0):
        with pytest.raises(InputError, match="M_bar"):
            HydroelasticModel(bad, 1.0, 1.0)
        with pytest.raises(InputError, match="M_bar"):
            mass_free_roots(bad, 3)
    with pytest.raises(InputError, match="m_bar"):
        HydroelasticModel(1.0, np.inf, 1.0)


# --- item 2: files read defensively -----------------------------------------------------------

def test_directory_empty_missing_files(tmp_path, capsys):
    empty = tmp_path / "empty.toml"
    empty.write_text("  \n")
    for path, needle in ((tmp_path, "directory"), (empty, "empty"),
                         (tmp_path / "missing.toml", "cannot read")):
        code, _, err = run_cli(["properties", path], capsys)
        assert_one_line_error(code, err, needle)
        with pytest.raises(InputError, match=needle):
            load_controller(path)


def test_binary_trajectory(demo_copy, capsys):
    traj = demo_copy.parent / "bin.csv"
    traj.write_bytes(os.urandom(2000) + b"\x00")
    code, _, err = run_cli(["properties", demo_copy, "--trajectory", traj], capsys)
    assert_one_line_error(code, err, "binary")


def test_file_changing_while_read(tmp_path, monkeypatch):
    from gnc_slosh import _validate
    path = tmp_path / "v.toml"
    path.write_text("name = 'x'\n")
    real_stat = os.stat
    calls = []

    def stat(p, *a, **k):   # the second stat sees another size: the file grew while read
        st = real_stat(p, *a, **k)
        calls.append(p)
        if len(calls) >= 2:
            return os.stat_result((st.st_mode, st.st_ino, st.st_dev, st.st_nlink, st.st_uid,
                                   st.st_gid, st.st_size + 10, st.st_atime, st.st_mtime,
                                   st.st_ctime))
        return st

    monkeypatch.setattr(_validate.os, "stat", stat)
    with pytest.raises(InputError, match="changed while it was read"):
        _validate.read_text_file(path, "vehicle file")


# --- item 1: the command line's exit statuses --------------------------------------------------

def test_internal_error_is_one_line_exit_3(monkeypatch, capsys):
    import gnc_slosh.report.properties as rp

    def boom(*a, **k):
        raise ZeroDivisionError("synthetic bug")

    monkeypatch.setattr(rp, "frozen_time_properties", boom)
    code, _, err = run_cli(["properties", DEMO], capsys)
    assert code == 3 and "Traceback" not in err
    assert "internal error" in err and "bug" in err and "report" in err
    assert "ZeroDivisionError: synthetic bug" in err and "--debug" in err
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(ZeroDivisionError):
        cli.main(["--debug", "properties", str(DEMO)])
    with pytest.raises(ZeroDivisionError):
        cli.main(["properties", str(DEMO), "--debug"])


# --- item 3: atomic output -------------------------------------------------------------------

def test_failed_report_leaves_no_partial_files(tmp_path, monkeypatch):
    from gnc_slosh.report import _atomic
    from gnc_slosh.report._atomic import ReportFiles
    out = tmp_path / "out"
    with ReportFiles(out) as files:
        files.write_text("report.md", "old complete run")
    calls = []
    real_replace = _atomic.os.replace
    with pytest.raises(RuntimeError):
        with ReportFiles(out) as files:
            files.write_text("report.md", "half")
            with files.open("data.csv") as fh:
                fh.write("1,2")
            calls.append(1)
            raise RuntimeError("failure while writing")
    assert sorted(p.name for p in out.iterdir()) == ["report.md"]
    assert (out / "report.md").read_text() == "old complete run"
    assert real_replace is _atomic.os.replace


def test_danger_zone_report_write_is_atomic(tmp_path, monkeypatch):
    """A failure in the last file of the report leaves none of the others."""
    import gnc_slosh.report.danger_zone as rdz
    from gnc_slosh import danger_zone
    v = load_vehicle(DEMO)
    result = danger_zone(v, times=[0.0, 1.0])

    def broken(*a, **k):
        raise RuntimeError("markdown failed")

    monkeypatch.setattr(rdz, "_markdown", broken)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        rdz.write_report(result, v, out)
    assert list(out.iterdir()) == []
    monkeypatch.undo()
    paths = rdz.write_report(result, v, out)
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in paths)
    assert {p.name for p in paths} >= {"report.md", "danger_zone.csv", "danger_zone.json",
                                       "danger_zone.png"}


# --- every sub-command on broken inputs ---------------------------------------------------------

def _broken_files(tmp_path):
    """name -> a broken vehicle-like input file (or folder)."""
    d = tmp_path / "broken"
    d.mkdir()
    files = {"binary": d / "binary.toml", "directory": d / "folder.toml", "empty": d / "empty.toml",
             "missing": d / "missing.toml", "not_toml": d / "not_toml.toml",
             "latin1": d / "latin1.toml", "huge": d / "huge.toml", "bad_traj": d / "bad_traj.toml"}
    files["binary"].write_bytes(os.urandom(512) + b"\x00")
    files["directory"].mkdir()
    files["empty"].write_text("")
    files["not_toml"].write_text("this is [not = toml\n")
    files["latin1"].write_bytes("name = \"Fus\u00e9e\"\n".encode("latin-1"))
    for name in ("demonstrator_trajectory.csv",):
        (d / name).write_text((VEHICLES / name).read_text())
    demo = (VEHICLES / "demonstrator.toml").read_text()
    files["huge"].write_text(demo.replace("radius = 0.53", "radius = 1e300", 1))
    (d / "bad.csv").write_text("time [s],thrust [N]\n0,1e300\n1,nan\n")
    files["bad_traj"].write_text(demo.replace('"demonstrator_trajectory.csv"', '"bad.csv"'))
    return files


def _subcommand_argvs(name, path, tmp_path):
    """Argument lists running sub-command ``name`` on the broken file ``path``."""
    out = tmp_path / "out"
    if name == "danger-zone":
        return [[name, path, "--out", out, "--quiet"]]
    if name == "properties":
        return [[name, path]]
    if name == "margins":
        return [[name, path, "--controller", DEMO_CTRL, "--out", out, "--quiet"],
                [name, DEMO, "--controller", path, "--out", out, "--quiet"]]
    if name == "dispersions":
        disp = str(Path(DEMO).with_name("demonstrator_dispersions.toml"))
        opts = ["--samples", "2", "--workers", "0", "--no-worst-case", "--out", out, "--quiet"]
        return [[name, path, "--controller", DEMO_CTRL, "--dispersions", disp, *opts],
                [name, DEMO, "--controller", path, "--dispersions", disp, *opts],
                [name, DEMO, "--controller", DEMO_CTRL, "--dispersions", path, *opts]]
    if name == "tune":
        req = str(Path(DEMO).with_name("demonstrator_requirements.toml"))
        return [[name, path, "--requirements", req, "--out", out, "--quiet"],
                [name, DEMO, "--requirements", path, "--out", out, "--quiet"]]
    if name == "simulate":
        return [[name, path, "demonstrator_gust_scenario", "--out", out, "--quiet"],
                [name, DEMO, path, "--out", out, "--quiet"]]
    if name == "vehicles":
        return []   # lists the bundled files: it reads no input file
    return [[name, path]]   # sub-commands added later: their first argument is a file


def test_every_subcommand_on_broken_inputs(tmp_path, capsys):
    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")
    names = list(sub.choices)
    assert {"danger-zone", "properties", "margins"} <= set(names)
    files = _broken_files(tmp_path)
    for name in names:
        for kind, path in files.items():
            for argv in _subcommand_argvs(name, path, tmp_path):
                code, _, err = run_cli(argv, capsys)
                assert code == 2, (name, kind, err)
                assert "Traceback" not in err, (name, kind, err)
                assert err.strip() and len(err.strip().splitlines()) <= 2, (name, kind, err)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, needle", [
    (["danger-zone", DEMO, "--modes", "100000"], "n_modes"),
    (["danger-zone", DEMO, "--modes", "-1"], "n_modes"),
    (["danger-zone", DEMO, "--modes", "inf"], "--modes"),
    (["danger-zone", DEMO, "--bandwidth", "nan"], "bandwidth"),
    (["properties", DEMO, "--step", "1e-9"], "--step"),
    (["properties", DEMO, "--step", "abc"], "--step"),
    (["margins", DEMO, "--controller", DEMO_CTRL, "--break-at", "nope"], "--break-at"),
    (["no-such-command"], "invalid choice"),
])
def test_bad_options_are_one_line_exit_2(tmp_path, capsys, argv, needle):
    code, _, err = run_cli(argv + ["--out", tmp_path / "o"] if argv[0] in ("danger-zone",
                                                                         "margins") else argv,
                           capsys)
    assert code == 2 and "Traceback" not in err and needle in err, err


def test_film_never_sloshes_and_tiny_gamma_only_matters_where_modes_are_active(demo_copy):
    """Found in review: a liquid film (below 1e-6 m) with a tiny min_fill_ratio was an
    active pendulum of zero frequency; an axial acceleration in (0, 1e-9) m/s^2 at a time
    with no active mode raised InputError naming the tank."""
    from dataclasses import replace
    from gnc_slosh.errors import PhysicsError
    from gnc_slosh.properties import frozen_time_properties
    # thrust = drag at every time: Gamma = 0 with active LOX modes is a PhysicsError naming
    # the trajectory and the time, never an InputError about a tank's 'accel'
    traj0 = trajectory_with(demo_copy, "thrust", "0", name="coast.csv")
    with pytest.raises(PhysicsError, match=r"coast\.csv.*t = "):
        frozen_time_properties(load_vehicle(demo_copy, trajectory=traj0))
    traj = trajectory_with(demo_copy, "propellant_mass:LH2", "1e-9")      # a film
    demo_copy.write_text(demo_copy.read_text().replace("initial_propellant = 264.0",
                                                       "initial_propellant = 1e-9"))
    v = replace(load_vehicle(demo_copy, trajectory=traj), min_fill_ratio=1e-12)
    p = frozen_time_properties(v)
    lh2 = np.array([o == "LH2" for o in p.slosh_tank])
    assert not p.slosh_active[:, lh2].any() and p.slosh_active[:, ~lh2].any()
    assert np.all(np.isfinite(p.slosh_omega)) and np.all(np.isfinite(p.slosh_damping_ratio))
