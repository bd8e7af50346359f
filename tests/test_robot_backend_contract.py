"""One contract, every backend: PyBullet (kinematic) and a Franka through franky against franky-sim."""

import numpy as np
import pytest

from stargazer.robot.backend import Backend, BackendError
from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.robot.smoother import JointSmoother

TARGET = NEUTRAL_Q + np.array([0.15, -0.1, 0.1, 0.12, -0.15, 0.1, 0.2])


@pytest.fixture(scope="module", params=["pybullet", pytest.param("franka", marks=pytest.mark.slow)])
def backend(request):
    if request.param == "pybullet":
        from stargazer.robot.pybullet_backend import PyBulletBackend

        b = PyBulletBackend(render_size=(160, 90))
        yield b
        b.close()
    else:
        from stargazer.robot.franky_backend import FrankyBackend, FrankySim

        with FrankySim() as sim:
            b = FrankyBackend(sim.host, allow_no_realtime=True, yes=True, dynamics_factor=0.5)
            yield b
            b.close()


def stream(backend, kin, q_from, q_to, seconds=1.2):
    sm = JointSmoother(kin.limits, q_from)
    sm.set_target(q_to)
    for _ in range(int(seconds * 1000)):
        o = sm.update()
        backend.command(o.q, o.dq)
    return sm


def tolerance(backend) -> float:
    # franky-sim's MuJoCo joint controllers leave ~1-2e-2 rad of steady-state sag; PyBullet is exact
    return 0.03 if backend.name == "franka" else 1e-9


def test_contract(backend, kin):
    assert isinstance(backend, Backend)
    tol = tolerance(backend)
    backend.start(NEUTRAL_Q)
    s = backend.state()
    assert s.q.shape == (7,) and s.dq.shape == (7,)
    np.testing.assert_allclose(s.q, NEUTRAL_Q, atol=tol)
    sm = stream(backend, kin, NEUTRAL_Q, TARGET)
    assert sm.at_rest
    backend.set_instructor(None)
    img = backend.render(60)
    assert img is None or (img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8)
    backend.stop()
    np.testing.assert_allclose(backend.state().q, TARGET, atol=tol)
    assert np.abs(backend.state().dq).max() < 0.05


def test_command_outside_limits_never_reaches_the_arm(backend, kin):
    backend.start(NEUTRAL_Q)
    bad = NEUTRAL_Q.copy()
    bad[0] = kin.limits.upper[0] + 0.2
    with pytest.raises(BackendError, match="joint 1 position"):
        backend.command(bad, np.zeros(7))
    with pytest.raises(BackendError, match="not finite"):
        backend.command(np.full(7, np.nan), np.zeros(7))
    backend.stop()
    np.testing.assert_allclose(backend.state().q, NEUTRAL_Q, atol=tolerance(backend))
    with pytest.raises(BackendError, match="start configuration rejected"):
        backend.start(bad)
