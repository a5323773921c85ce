"""The bundled tuned controllers verify between samples (issue 28 acceptance).

Each bundled tuned controller meets its own file's requirements (margins, loop-shape limits,
crossover range) on its vehicle under the continuous verification of
:func:`gnc_slosh.analysis.continuous.continuous_margins`; the slow test is the independent
check the issue asks for: the plain margin engine every 0.01 s over the whole trajectory
(no refinement, no continuation), the band maxima refined in frequency at every sample.
"""

import numpy as np
import pytest

from gnc_slosh.analysis.band_peaks import band_peaks_db
from gnc_slosh.analysis.continuous import continuous_margins
from gnc_slosh.analysis.loop import controller_margins
from gnc_slosh.description import load_vehicle
from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.controller import load_controller
from gnc_slosh.report.margins import requirement_check

#: (vehicle, tuned controller) pairs bundled with the package.
TUNED = [("demonstrator", "demonstrator_hinf_controller"), ("expendable", "expendable_tuned_controller"),
         ("expendable", "expendable_nominal_tuned_controller")]


def _load(vehicle, controller):
    return (load_vehicle(bundled_path(vehicle, "vehicle")),
            load_controller(bundled_path(controller, "controller")))


def _bands(ctrl):
    return [(b.omega_min, b.omega_max) for b in ctrl.gain_bands]


@pytest.mark.parametrize("vehicle,controller", TUNED)
def test_continuous_verification_passes(vehicle, controller):
    v, c = _load(vehicle, controller)
    cm = continuous_margins(v, c, bands=_bands(c))
    chk = requirement_check(cm.stack, c.requirements, bands=c.gain_bands,
                            band_peak_db=cm.band_peak_db, crossover=c.crossover)
    assert cm.complete
    assert cm.unstable_spans() == []
    assert chk["ok"].all(), {k: cm.times[~m][:5] for k, m in chk.items() if not m.all()}


@pytest.mark.slow
@pytest.mark.parametrize("vehicle,controller", TUNED)
def test_independent_check_every_10_ms(vehicle, controller):
    v, c = _load(vehicle, controller)
    t = np.asarray(v.trajectory.t, float)
    lo, hi = max(t[0], c.gains.time[0]), min(t[-1], c.gains.time[-1])
    fine = np.round(np.arange(lo, hi + 1e-9, 0.01), 9)
    fine = fine[fine <= hi]
    for part in np.array_split(fine, max(1, fine.size // 2000)):
        st = controller_margins(v, c, part)
        peaks = band_peaks_db(st, _bands(c)) if c.gain_bands else None
        chk = requirement_check(st, c.requirements, bands=c.gain_bands, band_peak_db=peaks,
                                crossover=c.crossover)
        assert st.closed_loop_stable.all(), part[~st.closed_loop_stable][:5]
        assert chk["ok"].all(), {k: part[~m][:5] for k, m in chk.items() if not m.all()}
