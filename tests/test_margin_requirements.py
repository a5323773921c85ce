"""One margin-requirement type and one evaluator (issue 25 item 2).

MarginRequirements (upper and lower GM, PM, DM, disk margin; one set of bounds) is the
``[requirements]`` of a controller file and the ``[margins]`` of a requirements file; its
signed deficits are the one evaluator, and ``gnc-slosh margins`` (requirement_check),
``gnc-slosh dispersions`` (requirement_failures) and ``gnc-slosh tune`` (margin_deficits) are
views of it, with one rule: undefined is a failure.  Expected verdicts are written by hand
from the definitions (GM+ >= goal, GM- <= -goal, PM >= goal, alpha >= goal, DM >= goal).
"""

import numpy as np
import pytest

from gnc_slosh.cli import main
from gnc_slosh.description import load_controller
from gnc_slosh.description.controller import Requirements, controller_from_dict
from gnc_slosh.description.margin_requirements import MarginRequirements
from gnc_slosh.description.requirements import MarginGoals
from gnc_slosh.dispersions.statistics import requirement_failures
from gnc_slosh.errors import InputError
from gnc_slosh.report.margins import requirement_check
from gnc_slosh.tuning import margin_deficits
from test_false_pass_cli import _stack
from test_tune import REQ, _req

# five loops: all met; GM+ 7 dB (short of 8); GM- -5 dB (meets 4, not 6); NaN phase margin on
# a "stable" loop; unstable
GMU = np.array([9.0, 7.0, 9.0, 9.0, 9.0])
GML = np.array([-6.5, -6.5, -5.0, -6.5, -6.5])
PM = np.array([40.0, 40.0, 40.0, np.nan, 40.0])
DISK = np.array([0.5, 0.5, 0.5, 0.5, 0.5])
DM = np.full(5, 0.1)
STABLE = np.array([True, True, True, True, False])
REQ_8_4 = MarginRequirements(gain_margin_upper_db=8.0, gain_margin_lower_db=4.0)


def test_one_type_sugar_and_bounds():
    assert Requirements is MarginRequirements and MarginGoals is MarginRequirements
    r = MarginRequirements(gain_margin_db=5.0)
    assert (r.gain_margin_upper_db, r.gain_margin_lower_db, r.gain_margin_db) == (5.0, 5.0, 5.0)
    assert REQ_8_4.gain_margin_db == 4.0 and not REQ_8_4.is_symmetric
    for field, bad in (("gain_margin_upper_db", 40.0), ("gain_margin_lower_db", -1.0),
                       ("phase_margin_deg", 180.0), ("disk_margin", 2.0),
                       ("delay_margin", 1.5), ("gain_margin_db", np.nan)):
        with pytest.raises(InputError, match=field):
            MarginRequirements(**{field: bad})


def test_controller_file_takes_upper_and_lower_or_the_sugar_not_both():
    base = {"gains": {"time": [0.0, 1.0], "attitude": [1.0, 1.0], "rate": [0.1, 0.1]}}
    c = controller_from_dict({**base, "requirements": {"gain_margin_upper_db": 8.0,
                                                        "gain_margin_lower_db": 4.0}}, "c.toml")
    assert c.requirements == REQ_8_4
    assert controller_from_dict({**base, "requirements": {"gain_margin_db": 4.0}},
                                "c.toml").requirements == MarginRequirements(4.0, 4.0)
    with pytest.raises(InputError, match="c.toml.*requirements.gain_margin_upper_db.*not both"):
        controller_from_dict({**base, "requirements": {"gain_margin_db": 4.0,
                                                        "gain_margin_upper_db": 8.0}}, "c.toml")


def test_the_three_views_agree_and_undefined_is_a_failure():
    d = REQ_8_4.deficits(STABLE, GMU, GML, PM, DISK, DM)
    assert d.met["ok"].tolist() == [True, False, True, False, False]
    assert d.met["gain_margin_upper"].tolist() == [True, False, True, False, False]
    assert d.met["gain_margin_lower"].tolist() == [True, True, True, False, False]
    assert np.isinf(d.values["stability"][3:]).all()      # NaN margin: every deficit inf
    assert d.values["gain_margin_upper"][1] == pytest.approx(1.0)
    assert d.values["gain_margin_lower"][2] == pytest.approx(-1.0)   # 1 dB of slack
    # gnc-slosh margins
    st = _stack(gain_margin_upper=10 ** (GMU / 20), gain_margin_lower=10 ** (GML / 20),
                phase_margin=np.radians(PM), delay_margin=DM, disk_margin=DISK,
                closed_loop_stable=STABLE, times=np.arange(5.0), delay=np.zeros(5),
                disk_margin_skewed=DISK, disk_omega=np.ones(5), consistent=np.ones(5, bool),
                open_loop_unstable_poles=np.zeros(5, int), closed_loop_unstable_poles=np.zeros(5),
                nyquist_encirclements=np.zeros(5))
    chk = requirement_check(st, REQ_8_4)
    assert chk["ok"].tolist() == d.met["ok"].tolist()
    assert chk["gm_upper"].tolist() == d.met["gain_margin_upper"].tolist()
    # gnc-slosh dispersions: the same loops as 5 samples at one time
    from types import SimpleNamespace
    res = SimpleNamespace(gain_margin_upper=10 ** (GMU / 20)[:, None],
                          gain_margin_lower=10 ** (GML / 20)[:, None],
                          phase_margin=np.radians(PM)[:, None], delay_margin=DM[:, None],
                          disk_margin=DISK[:, None], closed_loop_stable=STABLE[:, None],
                          valid=np.ones(5, bool))
    bad = requirement_failures(res, REQ_8_4)
    assert (~bad["any"][:, 0]).tolist() == d.met["ok"].tolist()
    # before: a NaN margin with a requirement of 0 (none) passed in dispersions
    no_dm = MarginRequirements(delay_margin=0.0)
    res.delay_margin = np.array([0.1, 0.1, 0.1, 0.1, np.nan])[:, None]
    res.closed_loop_stable = np.ones((5, 1), bool)
    assert requirement_failures(res, no_dm)["any"][4, 0]
    # gnc-slosh tune: the deficits of the goals that are set
    m = margin_deficits(REQ_8_4, STABLE, GMU, GML, PM, DISK, DM)
    assert set(m) == {"stability", "gain_margin_upper", "gain_margin_lower", "phase_margin"}
    assert np.array_equal(m["gain_margin_upper"], d.values["gain_margin_upper"])


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_tune_to_8_db_upper_4_db_lower_writes_both_and_margins_checks_both(tmp_path):
    """The issue's test: the tuned controller file carries 8 dB upper / 4 dB lower (it used to
    carry min = 4 dB on both sides), and ``gnc-slosh margins`` on it checks both: its report
    states both and its verdict equals the tune's at every time."""
    import json
    p = _req(tmp_path, times="[0.0, 20.0]")
    p.write_text(REQ.format(gm=6.0, pm=30.0, times="[0.0, 20.0]").replace(
        "gain_margin_upper_db = 6.0", "gain_margin_upper_db = 8.0").replace(
        "gain_margin_lower_db = 6.0", "gain_margin_lower_db = 4.0"))
    out = tmp_path / "tune"
    code = main(["tune", str(tmp_path / "tiny.toml"), "--requirements", str(p),
                 "--out", str(out), "--quiet"])
    text = (out / "controller.toml").read_text()
    assert "gain_margin_upper_db = 8.0" in text and "gain_margin_lower_db = 4.0" in text
    assert load_controller(out / "controller.toml").requirements == REQ_8_4
    assert main(["margins", str(tmp_path / "tiny.toml"), "--controller",
                 str(out / "controller.toml"), "--out", str(tmp_path / "m"), "--quiet"]) == code
    report = (tmp_path / "m" / "report.md").read_text()
    assert "upper gain margin >= 8 dB, lower <= -4 dB" in report
    js = json.loads((tmp_path / "m" / "margins.json").read_text())
    assert js["requirements"]["gain_margin_upper_db"] == 8.0
    assert js["requirements"]["gain_margin_lower_db"] == 4.0
