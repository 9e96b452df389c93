"""The exported FMU in a real FMI host (FMPy): validation, the plant driven by the proportional
baseline's inputs against ``cohydra.simulate``, two instances in one process, bad calls."""

from __future__ import annotations

import zipfile
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest

import cohydra

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackFreeMemoryTYPE, fmi2CallbackLoggerTYPE  # noqa: E402
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, calloc, free  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402


@pytest.fixture(scope="module")
def magnum_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return cohydra.export_fmu(config="magnum", out=tmp_path_factory.mktemp("fmu") / "magnum.fmu")


@pytest.mark.parametrize("source", ["R13", "R5", "magnum3"])
def test_fmpy_validation_finds_no_problem(source: str, tmp_path: Path) -> None:
    kw = {"config": source} if source == "magnum3" else {"source": source}
    path = cohydra.export_fmu(out=tmp_path / f"{source}.fmu", **kw)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    n = 3 if source == "magnum3" else 2
    names = {v.name: v for v in md.modelVariables}
    assert {f"u[{k}]" for k in range(3 * n)} <= set(names) and f"lift[{n - 1}]" in names
    assert all(v.type == "Real" and (v.causality == "output" or v.start is not None) for v in md.modelVariables)
    assert all(v.unit or v.name in ("friction_scale", "solver_tolerance") for v in md.modelVariables)
    with zipfile.ZipFile(path) as z:
        assert f"binaries/linux64/{md.coSimulation.modelIdentifier}.so" in z.namelist()
        assert {"resources/plant.json", "resources/fmu.json"} <= set(z.namelist())


def test_plant_driven_by_the_baselines_inputs_reproduces_simulate(magnum_fmu: Path) -> None:
    """The proportional baseline's valve voltages, recorded by ``cohydra.simulate`` (sampled at 1 ms,
    RK4 at 0.1 ms), fed to the FMU as piecewise-constant inputs with the same solver step: the same
    pose at every communication point (the object rises 13 mm in 0.3 s)."""
    res = cohydra.simulate("magnum", gain=30.0, duration=0.3, dt=1e-4, progress=False)
    t, u, pose = res.t, res["u"], res["X"]
    names = [f"u[{k}]" for k in range(6)]
    times = np.repeat(t, 2)[1:]  # a step at every sample: (t_k, u_{k-1}), (t_k, u_k)
    values = np.repeat(u, 2, axis=0)[:-1]
    sig = np.zeros(len(times), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    sig["time"] = times
    for k, n in enumerate(names):
        sig[n] = values[:, k]
    out = fmpy.simulate_fmu(str(magnum_fmu), start_time=0.0, stop_time=float(t[-1]), step_size=1e-3, input=sig,
                            output=["x_o", "y_o", "psi_o"], start_values={"solver_step": 1e-4})
    assert len(out) == len(t)
    assert np.abs(pose[:, 1] - pose[0, 1]).max() > 0.01, "the baseline lifts the object"
    for i, name in enumerate(["x_o", "y_o", "psi_o"]):
        err = np.abs(out[name] - pose[:, i]).max()
        assert err < 1e-9, f"{name}: FMU vs simulate differ by {err}"


class _Host:
    """An FMPy slave with a logger that keeps the FMU's messages."""

    def __init__(self, path: Path, name: str) -> None:
        self.messages: list[tuple[int, str]] = []
        md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)

        def log(_c: object, _name: bytes, status: int, _cat: bytes, message: bytes) -> None:
            self.messages.append((status, message.decode()))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(cb))  # FMPy's C proxy formats the variadic message
        except ImportError:  # pragma: no cover - FMPy without its logging helper
            pass
        self._cb = cb
        self.slave.instantiate(callbacks=cb, loggingOn=True)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def get(self, name: str) -> float:
        return float(self.slave.getReal([self.vr[name]])[0])

    def set(self, name: str, value: float) -> None:
        self.slave.setReal([self.vr[name]], [value])

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def test_two_instances_in_one_process_do_not_share_state(magnum_fmu: Path) -> None:
    a, b = _Host(magnum_fmu, "a"), _Host(magnum_fmu, "b")
    try:
        a.set("u[0]", 0.5)
        for k in range(50):
            a.slave.doStep(k * 1e-3, 1e-3)
            b.slave.doStep(k * 1e-3, 1e-3)
        assert abs(a.get("x_piston[0]") - b.get("x_piston[0]")) > 1e-6
        assert b.get("u[0]") == 0.0 and a.get("u[0]") == 0.5
    finally:
        a.close()
        b.close()


def test_bad_inputs_are_fmi2_errors_with_a_message(magnum_fmu: Path) -> None:
    h = _Host(magnum_fmu, "bad")
    with pytest.raises(FMICallException):
        h.set("u[0]", float("nan"))
    with pytest.raises(FMICallException):
        h.slave.doStep(0.0, -1e-3)
    with pytest.raises(FMICallException):
        h.slave.getReal([100_000])
    text = "\n".join(m for _, m in h.messages)
    assert "u[0] = NaN" in text
    assert "communication step -0.001" in text
    assert "unknown value reference 100000" in text
    assert all(status == 3 for status, _ in h.messages), h.messages  # fmi2Error
    h.slave.freeInstance()


def test_bad_export_requests_name_the_field(tmp_path: Path) -> None:
    with pytest.raises(cohydra.ConfigError, match="source"):
        cohydra.export_fmu("R13", tmp_path / "x.fmu", config="magnum")
    with pytest.raises(cohydra.ConfigError, match=r"\.fmu"):
        cohydra.export_fmu("R13", tmp_path / "x.zip")


def test_cli_writes_an_fmu(tmp_path: Path) -> None:
    from cohydra.cli import main

    assert main(["export-fmu", "R13", "--out", str(tmp_path / "r13.fmu")]) == 0
    assert validate_fmu(str(tmp_path / "r13.fmu")) == []


@pytest.mark.parametrize("sid", ["R13", "R1"])
def test_the_fmu_starts_where_the_scenario_does(sid: str, tmp_path: Path) -> None:
    """A tracking scenario starts at rest at its reference's start, a regulating one at its configured
    initial state (``Scenario.initial_state``): the FMU's first outputs are that state's."""
    sc = cohydra.Scenario.load(sid)
    x0 = sc.initial_state(cohydra.Plant(sc.plant_config))
    h = _Host(cohydra.export_fmu(sid, tmp_path / f"{sid}.fmu"), sid)
    try:
        got = [h.get(n) for n in ("x_o", "y_o", "psi_o", "p_in[0]", "p_out[5]")]
        want = [x0[0], x0[1], x0[2], x0[6], x0[6 + 6 + 5]]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    finally:
        h.close()


@pytest.fixture(scope="module")
def r13_loop(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return cohydra.export_fmu("R13", tmp_path_factory.mktemp("loop") / "r13_loop.fmu", with_controller=True)


def test_closed_loop_fmu_validates_and_declares_its_signals(r13_loop: Path) -> None:
    assert validate_fmu(str(r13_loop)) == []
    md = fmpy.read_model_description(str(r13_loop))
    names = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["dx_d", "dy_d", "dpsi_d"]
    assert {"x_d", "y_d", "psi_d", "u[5]", "F_int_x", "lift[1]"} <= {n for n, v in names.items() if v.causality == "output"}
    # the scenario's integrator (tsit5 at rtol 1e-5) is the default of the solver parameters
    sim = cohydra.Scenario.load("R13").simulation
    assert float(names["solver_tolerance"].start) == sim["rtol"]
    with zipfile.ZipFile(r13_loop) as z:
        assert "resources/loop.json" in z.namelist()


def test_closed_loop_fmu_reproduces_run(r13_loop: Path) -> None:
    """FMPy steps the closed-loop FMU of R13 at the controller period (1 ms) with the scenario's own
    integrator: the pose at every recorded sample of ``cohydra.run("R13")`` to within 1e-6 m (the
    issue's bound; the core's loop is the same code, so the difference is expected at round-off)."""
    res = cohydra.run("R13", progress=False)
    sc = cohydra.Scenario.load("R13")
    out = fmpy.simulate_fmu(str(r13_loop), start_time=0.0, stop_time=float(sc.simulation["duration"]), step_size=1e-3, output_interval=1e-3,
                            output=["x_o", "y_o", "psi_o", "y_d", "u[0]"])
    every = int(sc.simulation["record_every"])
    fmu = out[::every]
    assert len(fmu) == len(res.t)
    np.testing.assert_allclose(fmu["time"], res.t, atol=1e-12)
    pose = res["X"]
    assert pose[:, 1].max() - pose[0, 1] > 0.25, "the object is lifted 0.3 m"
    err = max(np.abs(fmu[n] - pose[:, i]).max() for i, n in enumerate(["x_o", "y_o", "psi_o"]))
    print(f"closed-loop FMU vs cohydra.run(R13): largest pose difference {err:.3g} m over {len(fmu)} samples")
    assert err < 1e-6, f"pose differs by {err} m"
    np.testing.assert_allclose(fmu["y_d"], res["X_d"][:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(fmu["u[0]"], res["u"][:, 0], rtol=0, atol=1e-6)


def test_closed_loop_fmu_follows_a_shifted_reference(r13_loop: Path) -> None:
    """A 10 mm shift of y_d from 3 s on: the reference output moves by it and the object follows."""
    sig = np.zeros(3, dtype=[("time", np.float64)] + [(n, np.float64) for n in ("dx_d", "dy_d", "dpsi_d")])
    sig["time"] = [0.0, 3.0, 3.0]
    sig["dy_d"] = [0.0, 0.0, 0.01]
    out = fmpy.simulate_fmu(str(r13_loop), start_time=0.0, stop_time=5.0, step_size=1e-3, output_interval=1e-3, input=sig,
                            output=["y_o", "y_d"])
    base = fmpy.simulate_fmu(str(r13_loop), start_time=0.0, stop_time=5.0, step_size=1e-3, output_interval=1e-3, output=["y_o", "y_d"])
    before, after = out["time"] < 3.0 - 1e-9, out["time"] > 3.0 + 1e-9  # FMPy records t = 3 s before the change
    np.testing.assert_array_equal(out["y_o"][before], base["y_o"][before])
    np.testing.assert_allclose((out["y_d"] - base["y_d"])[after], 0.01, atol=1e-12)
    assert abs(out["y_o"][-1] - base["y_o"][-1] - 0.01) < 1e-3, "the object follows the shift within 1 mm in 2 s"


def test_closed_loop_fmu_refuses_a_step_that_is_not_whole_periods(r13_loop: Path) -> None:
    h = _Host(r13_loop, "loop")
    with pytest.raises(FMICallException):
        h.slave.doStep(0.0, 1.5e-3)
    assert any("whole number of controller periods" in m for _, m in h.messages), h.messages
    h.slave.doStep(0.0, 2e-3)  # a refused step changes nothing: the FMU steps on from 0
    assert h.get("y_d") == pytest.approx(cohydra.Scenario.load("R13").reference_start()[1], abs=1e-6)
    h.close()


def test_cli_writes_a_closed_loop_fmu(tmp_path: Path) -> None:
    from cohydra.cli import main

    assert main(["export-fmu", "R13", "--with-controller", "--out", str(tmp_path / "loop.fmu")]) == 0
    md = fmpy.read_model_description(str(tmp_path / "loop.fmu"))
    assert "closed loop" in md.modelName
    with pytest.raises(cohydra.ConfigError, match="with_controller"):
        cohydra.export_fmu(config="magnum", out=tmp_path / "x.fmu", with_controller=True)
