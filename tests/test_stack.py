"""The stacked pitch-plane model (gnc_slosh.models.stack): every point equal to the single-point
model, across modes freezing, stacks of any leading shape, signal selection, stacked loops
against the python-control interconnect, bad input."""

from dataclasses import replace
from pathlib import Path

import control
import numpy as np
import pytest

from gnc_slosh import conventions as cv
from gnc_slosh import load_vehicle
from gnc_slosh.analysis import loop_margins
from gnc_slosh.analysis.loop import controller_margins, loop_transfer, stacked_loop_margins
from gnc_slosh.description.controller import load_controller
from gnc_slosh.errors import InputError
from gnc_slosh.models import PitchPlaneStack, pitch_plane_model, pitch_plane_models
from gnc_slosh.properties import FrozenTimeProperties, frozen_time_properties

VEHICLES = Path(__file__).resolve().parents[1] / "vehicles"


def _vehicle(name, min_fill_ratio=None):
    v = load_vehicle(VEHICLES / f"{name}.toml")
    # min_fill_ratio = 2: a tank holding less than twice its radius of liquid freezes its modes
    return v if min_fill_ratio is None else replace(v, min_fill_ratio=min_fill_ratio)


def _same_model(a, b, states=None):
    for m in "ABCD":
        np.testing.assert_array_equal(np.asarray(getattr(a, m)), np.asarray(getattr(b, m)))
    assert a.state_labels == (b.state_labels if states is None else states)
    assert a.input_labels == b.input_labels
    assert a.output_labels == b.output_labels


@pytest.mark.parametrize("ratio", [None, 2.0], ids=["nominal", "freezing"])
@pytest.mark.parametrize("name", ["demonstrator", "expendable"])
def test_every_point_equals_the_single_point_model(name, ratio):
    props = frozen_time_properties(_vehicle(name, ratio))
    stack = pitch_plane_models(props)
    assert len(stack) == len(props)
    if ratio is not None:
        assert len(stack.groups) == 2                           # the state count changes
        assert len({g.n_states for g in stack.groups}) == 2
    covered = np.sort(np.concatenate([g.index for g in stack.groups]))
    np.testing.assert_array_equal(covered, np.arange(len(props)))
    for i in range(len(props)):
        _same_model(stack.at(i), pitch_plane_model(props.flight_point(i)))


def test_select_restricts_signals_in_the_given_order():
    props = frozen_time_properties(_vehicle("demonstrator", 2.0))
    stack = pitch_plane_models(props)
    outs, ins = [cv.THETA_DOT_IMU, cv.THETA], [cv.WIND, cv.DELTA_TVC]
    sub = stack.select(outputs=outs, inputs=ins)
    assert sub.outputs == tuple(outs) and sub.inputs == tuple(ins)
    for i in (0, len(props) - 1):
        full = pitch_plane_model(props.flight_point(i))
        _same_model(sub.at(i), full[outs, ins], full.state_labels)   # indexing drops states
    # selections compose
    full = pitch_plane_model(props.flight_point(3))
    _same_model(sub.select(outputs=[cv.THETA]).at(3), full[[cv.THETA], ins], full.state_labels)
    with pytest.raises(InputError, match="'q_bar'"):
        stack.select(outputs=["q_bar"])


def _stack_props(a, b):
    """Two FrozenTimeProperties of equal times stacked along a new leading axis (samples)."""
    return FrozenTimeProperties.concat([a.tile(1), b.tile(1)])


def test_leading_shape_samples_by_times():
    v = _vehicle("expendable")
    t = np.linspace(*v.trajectory.span, 9)
    heavy = replace(v, structure=replace(v.structure, mass=1.1 * v.structure.mass))
    pa, pb = frozen_time_properties(v, t), frozen_time_properties(heavy, t)
    stack = pitch_plane_models(_stack_props(pa, pb))
    assert stack.shape == (2, 9) and len(stack) == 18
    for k in (0, 4, 8):
        _same_model(stack.at((0, k)), pitch_plane_model(pa.flight_point(k)))
        _same_model(stack.at((1, k)), pitch_plane_model(pb.flight_point(k)))
        _same_model(stack.at(9 + k), stack.at((1, k)))          # flat index, C order
    assert not np.array_equal(stack.at((0, 4)).A, stack.at((1, 4)).A)


@pytest.mark.parametrize("break_at", [cv.DELTA_TVC, cv.THETA_IMU])
def test_stacked_loop_equals_interconnect_and_its_margins(break_at):
    """The stack's loop against the python-control interconnect of the single-point model
    (an independent construction, loop_transfer), frequency response and margins, across a
    change of state count."""
    v = _vehicle("expendable", 2.0)
    c = load_controller(VEHICLES / "expendable_controller.toml")
    t = np.linspace(*v.trajectory.span, 12)
    props = frozen_time_properties(v, t)
    loop = pitch_plane_models(props).loop(c, break_at=break_at)
    assert loop.delay == c.delay and loop.break_at == break_at
    assert len({g.factors[0][0].shape[-1] for g in loop.groups}) == 2
    m = stacked_loop_margins(loop)
    w = np.geomspace(0.05, 300.0, 60)
    for i in (0, 5, 11):
        ref = loop_transfer(pitch_plane_model(props.flight_point(i)), c, t[i], break_at=break_at)
        got = loop.at(i)
        np.testing.assert_allclose(got(1j * w), ref.L(1j * w), rtol=1e-8, atol=1e-12)
        r = loop_margins(ref.L, delay=ref.delay)
        for f in ("gain_margin_upper", "gain_margin_lower", "phase_margin", "disk_margin"):
            np.testing.assert_allclose(getattr(m, f)[i], getattr(r, f), rtol=1e-7, err_msg=f)
        assert bool(m.closed_loop_stable[i]) == r.closed_loop_stable
    direct = controller_margins(v, c, t, break_at=break_at)
    assert direct == m                                  # result classes compare by value


def test_stack_compares_by_value_and_is_read_only():
    props = frozen_time_properties(_vehicle("demonstrator"), [10.0, 20.0])
    a, b = pitch_plane_models(props), pitch_plane_models(props)
    assert a == b
    other = pitch_plane_models(frozen_time_properties(_vehicle("demonstrator"), [10.0, 21.0]))
    assert a != other
    g = a.groups[0]
    for arr in (g.A, g.B, g.index, g.arguments["mass"]):
        with pytest.raises(ValueError):
            arr[...] = 0


def test_bad_input():
    props = frozen_time_properties(_vehicle("demonstrator"), [10.0, 20.0])
    stack = pitch_plane_models(props)
    with pytest.raises(InputError, match="props"):
        pitch_plane_models(stack)
    for bad in (2, -3, 1.0, True, (0, 1), "0"):
        with pytest.raises(InputError, match="PitchPlaneStack.at"):
            stack.at(bad)
    assert isinstance(stack, PitchPlaneStack)
    c = load_controller(VEHICLES / "demonstrator_controller.toml")
    with pytest.raises(InputError, match="break_at"):
        stack.loop(c, break_at="alpha")
    with pytest.raises(InputError, match="theta_imu"):
        stack.select(outputs=[cv.THETA]).loop(c)
    with pytest.raises(InputError, match="must be a gnc_slosh.models.StackedLoop"):
        stacked_loop_margins(stack)
    sys_ = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(InputError):
        stacked_loop_margins(sys_)
