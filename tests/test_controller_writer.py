"""description.dump_controller (issue 25): the inverse of load_controller.

Round trips: every bundled controller read, dumped and read again is the same controller
(every compared field, arrays bit for bit); dumping that again gives the same text; and the
bundled tuned controller, written by ``gnc-slosh tune``, is reproduced line for line below
its comment header.
"""

import dataclasses

import numpy as np
import pytest

from gnc_slosh.description import (Controller, FilterSection, GainSchedule,
                                   Requirements, Servo, dump_controller, load_controller)
from gnc_slosh.description.bundled import bundled_path

BUNDLED = ["demonstrator_controller", "expendable_controller", "demonstrator_hinf_controller",
           "expendable_tuned_controller", "expendable_nominal_tuned_controller"]


def _same(a, b):
    return a == dataclasses.replace(b, source=a.source) and dict(a.provenance) == dict(b.provenance)


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_controllers_round_trip(tmp_path, name):
    c = load_controller(bundled_path(name, "controller"))
    text = dump_controller(c, tmp_path / "c.toml")
    back = load_controller(tmp_path / "c.toml")
    assert _same(c, back)
    assert dump_controller(back) == text


def test_tuned_file_is_reproduced_exactly():
    path = bundled_path("expendable_tuned_controller", "controller")
    body = "\n".join(line for line in path.read_text().splitlines() if not line.startswith("#"))
    assert dump_controller(load_controller(path)).strip() == body.strip()


def test_every_filter_kind_first_order_servo_drift_gains_and_imu_round_trip(tmp_path):
    """Hand-made: a low-pass, a notch and a scheduled section, drift gains, a first-order
    servo, an IMU station, values that need all 17 digits."""
    g = GainSchedule(time=np.array([0.0, 10.0]), attitude=np.array([1.0 / 3.0, 2.0]),
                     rate=np.array([0.1, 0.2]), drift=np.array([1e-3, 2e-3]),
                     drift_rate=np.array([0.0, 5e-4]))
    f = (FilterSection(kind="lowpass", time=None, omega_zero=np.array([np.inf]),
                       zeta_zero=np.array([0.0]), omega_pole=np.array([30.0]),
                       zeta_pole=np.array([0.7])),
         FilterSection(kind="notch", time=None, omega_zero=np.array([18.8]),
                       zeta_zero=np.array([1e-3]), omega_pole=np.array([18.8]),
                       zeta_pole=np.array([0.5])),
         FilterSection(kind="section", time=np.array([0.0, 10.0]),
                       omega_zero=np.array([5.0, np.pi]), zeta_zero=np.array([0.2, 0.3]),
                       omega_pole=np.array([9.0, 11.0]), zeta_pole=np.array([0.6, 0.7])))
    c = Controller(name='a "quoted" name', source="hand", gains=g, filters=f,
                   actuator=Servo(omega=35.0, damping_ratio=None), delay=0.015,
                   requirements=Requirements(gain_margin_upper_db=8.0,
                                             gain_margin_lower_db=4.5, phase_margin_deg=35.0,
                                             delay_margin=0.01, disk_margin=0.3),
                   imu_station=12.25, provenance={"source": "test"})
    dump_controller(c, tmp_path / "c.toml", header=["a comment"])
    assert _same(c, load_controller(tmp_path / "c.toml"))
