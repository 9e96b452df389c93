"""Linear models with inputs and outputs (``cohydra.linearize_plant``, ``cohydra.linearize``) and their
python-control form: the model against the nonlinear plant, python-control against the core, and the
proportional baseline's stability limit (≈ 34 V/m, docs/model.md) found through python-control."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cohydra

control = pytest.importorskip("control")

LIFT = (1.15, -0.35, 0.0)
ROOT = Path(__file__).resolve().parents[1]


def _example():
    spec = importlib.util.spec_from_file_location("python_control_example", ROOT / "docs" / "examples" / "python_control.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_shapes_and_names() -> None:
    lin = cohydra.linearize_plant("magnum", LIFT)
    n, m = len(lin.names), len(lin.inputs)
    assert lin.A.shape == (n, n) and lin.B.shape == (n, m)
    assert lin.C.shape == (len(lin.outputs), n) and lin.D.shape == (len(lin.outputs), m)
    assert lin.inputs == [f"u[{k}]" for k in range(6)] + ["F_ext_x", "F_ext_y", "M_ext_z"]
    assert lin.outputs[:4] == ["x_o", "y_o", "psi_o", "x_piston[0]"] and lin.outputs[-3:] == ["F_int_x", "F_int_y", "M_int_z"]
    sys = lin.to_control()
    assert sys.input_labels == lin.inputs and sys.output_labels == lin.outputs and sys.state_labels == lin.names


@settings(max_examples=8, deadline=None)
@given(dx=st.floats(-0.02, 0.02), dy=st.floats(-0.02, 0.02), side=st.sampled_from(["positive", "negative", "mean"]))
def test_poles_are_the_eigenvalues_and_pose_rows_pick_the_state(dx: float, dy: float, side: str) -> None:
    lin = cohydra.linearize_plant("magnum", (LIFT[0] + dx, LIFT[1] + dy, 0.0), valve_side=side)
    poles = np.sort_complex(control.poles(lin.to_control()))
    eig = np.sort_complex(lin.eigenvalues)
    scale = np.abs(eig).max()
    assert np.abs(poles - eig).max() < 1e-9 * scale
    # the pose outputs are the first three states, with no feedthrough
    np.testing.assert_array_equal(lin.C[:3], np.eye(3, len(lin.names)))
    np.testing.assert_array_equal(lin.D[:3], 0.0)


def test_step_response_matches_the_nonlinear_plant() -> None:
    """A 0.01 V step on valve 0 from rest: the linear model's response over the first 50 ms equals the
    nonlinear plant's within 1 % of its peak (y_o and the cylinder's own piston)."""
    plant = cohydra.Plant("magnum")
    x0 = plant.static_state(LIFT, on_ground=False)
    lin = cohydra.linearize_plant(plant, LIFT, inputs="valves", outputs=("pose", "pistons"), valve_side="positive")
    du = np.zeros(6)
    du[0] = 0.01
    res = cohydra.simulate_python(plant, lambda m, xc: du, duration=0.05, x0=x0, period=1e-4, integrator="rk4", progress=False)
    t = res.t
    sys = lin.to_control()
    lin_out = control.forced_response(sys, T=t, U=np.outer(du, np.ones_like(t))).outputs
    for name, nonlinear in (("y_o", res["X"][:, 1]), ("x_piston[0]", res["x_piston"][:, 0])):
        linear = lin_out[sys.output_labels.index(name)]
        delta = nonlinear - nonlinear[0]
        peak = np.abs(linear).max()
        assert peak > 1e-6, f"{name}: the step moves it ({peak} m)"
        err = np.abs(delta - linear).max() / peak
        assert err < 0.01, f"{name}: linear vs nonlinear {err:.2%} of the peak"
    # the same step on the wrong valve side is not the same response: the side matters at u = 0
    neg = cohydra.linearize_plant(plant, LIFT, inputs="valves", outputs=("pose", "pistons"), valve_side="negative")
    neg_out = control.forced_response(neg.to_control(), T=t, U=np.outer(du, np.ones_like(t))).outputs
    i = sys.output_labels.index("x_piston[0]")
    assert np.abs(neg_out[i] - lin_out[i]).max() > 0.05 * np.abs(lin_out[i]).max()


def test_proportional_limit_through_python_control() -> None:
    """The largest stable uniform gain from python-control's feedback poles equals a bisection on the
    eigenvalues of A − k B C (numpy alone), and the ≈ 33.7 V/m the core's baseline test prints."""
    ex = _example()
    lin, sys = ex.plant_model()
    p = ex.pistons_only(sys)
    k_pc, mode = ex.gain_limit(p)
    rows = [i for i, s in enumerate(lin.outputs) if s.startswith("x_piston")]
    b, c = lin.B, lin.C[rows]

    def unstable(k: float) -> bool:
        ev = np.linalg.eigvals(lin.A - k * b @ c)
        return ev[np.abs(ev.imag) > 1.0].real.max() >= 0

    lo, hi = 1.0, 2000.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    assert k_pc == pytest.approx(lo, rel=1e-6)
    assert 33.6 < k_pc < 33.8, k_pc
    assert abs(mode.imag) / (2 * np.pi) == pytest.approx(43.3, abs=0.2)
    gm = k_pc / cohydra.DEMO_GAIN
    assert 1.0 < gm < 1.2


def test_closed_loop_model_of_a_scenario() -> None:
    lin = cohydra.linearize("R1", t=0.5, inputs=("valves",), outputs=("pose", "valves"))
    ns = len(lin.names)
    assert lin.B.shape == (ns, 6) and lin.D.shape == (9, 6)
    # the valve input adds to the controller's output (unsaturated at this point): D_uu = I
    np.testing.assert_allclose(lin.D[3:], np.eye(6), atol=0)
    poles = np.sort_complex(control.poles(lin.to_control()))
    assert np.abs(poles - np.sort_complex(lin.eigenvalues)).max() < 1e-9 * np.abs(lin.eigenvalues).max()


def test_bad_requests_name_the_field() -> None:
    with pytest.raises(cohydra.ConfigError, match="inputs"):
        cohydra.linearize_plant("magnum", LIFT, inputs=("valve",))
    with pytest.raises(cohydra.ConfigError, match="outputs"):
        cohydra.linearize_plant("magnum", LIFT, outputs=())
    with pytest.raises(cohydra.ConfigError, match="valve_side"):
        cohydra.linearize_plant("magnum", LIFT, valve_side="both")
    plant = cohydra.Plant("magnum")
    x = plant.static_state(LIFT, on_ground=False)
    x[7] = np.nan
    with pytest.raises(cohydra.CohydraError, match=r"p_in\[1\]"):
        cohydra.linearize_plant(plant, state=x)


def test_a_bad_group_is_refused_before_the_scenario_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    lz = sys.modules["cohydra.linearize"]  # the module (the package's attribute is the function)

    def no_run(*a: object, **k: object) -> None:
        raise AssertionError("the scenario ran before the groups were checked")

    monkeypatch.setattr(lz, "run", no_run)
    with pytest.raises(cohydra.ConfigError, match="inputs"):
        cohydra.linearize("R13", inputs=("valve",))
    with pytest.raises(cohydra.ConfigError, match="valve_side"):
        cohydra.linearize("R13", valve_side="both")


def test_the_reference_input_of_a_closed_loop() -> None:
    """The reference shift as an input group: named columns, a python-control system with those names,
    and a pose response to it (the controller follows the shifted reference); the plant alone and the
    regulating controller (iterative inverse kinematics) refuse it, naming the field."""
    lin = cohydra.linearize("R13", t=2.0, inputs=("reference",), outputs=("pose",))
    assert lin.inputs == ["dx_d", "dy_d", "dpsi_d"]
    assert lin.B.shape == (len(lin.names), 3) and np.abs(lin.B).max() > 1.0
    sys_ = lin.to_control()
    assert list(sys_.input_labels) == ["dx_d", "dy_d", "dpsi_d"]
    with pytest.raises(cohydra.ConfigError, match="inputs"):
        cohydra.linearize_plant("magnum", LIFT, inputs=("reference",))
    with pytest.raises(cohydra.ConfigError, match="inputs"):
        cohydra.linearize("R1", t=0.2, inputs=("reference",))
