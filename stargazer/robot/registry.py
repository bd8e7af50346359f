"""The backends ``--backend`` can name, in one table (the command line reads its choices here)::

    from stargazer.robot.registry import BACKENDS, make_backend
    sorted(BACKENDS)                                   # ['franka', 'pybullet']
    arm = make_backend("pybullet", render_size=(640, 360), egl=False)
    arm = make_backend("franka", host="172.16.0.2", yes=True)

Heavy modules (pybullet, franky) are imported only when a backend is made.
"""

from __future__ import annotations

from typing import Callable

from ..errors import UserError


def _pybullet(*, render_size=(640, 360), egl: bool = False, scene=None, **_ignored):
    from .pybullet_backend import PyBulletBackend

    return PyBulletBackend(render_size=tuple(render_size), egl=egl, scene=scene)


def _franka(*, host: str | None = None, yes: bool = False, allow_no_realtime: bool = False,
            dynamics_factor: float = 0.1, torque_thresholds=None, force_thresholds=None, **_ignored):
    try:
        from .franky_backend import FrankyBackend
    except ImportError as err:
        raise UserError(f"the franka backend is not available in this build ({err})") from None
    if not host:
        raise UserError("--backend franka needs --robot-host HOST")
    extra = {}
    if torque_thresholds is not None:
        extra["torque_thresholds"] = tuple(torque_thresholds)
    if force_thresholds is not None:
        extra["force_thresholds"] = tuple(force_thresholds)
    return FrankyBackend(host, yes=yes, allow_no_realtime=allow_no_realtime, dynamics_factor=dynamics_factor, **extra)


#: name -> (factory(**settings), one-line help)
BACKENDS: dict[str, tuple[Callable, str]] = {
    "pybullet": (_pybullet, "PyBullet simulation of the Panda and the workcell (the default)"),
    "franka": (_franka, "a real Franka Panda (or franky-sim) through franky-control"),
}


def make_backend(name: str, **settings):
    """The backend ``name`` with its settings; unknown names are a one-line :class:`UserError`."""
    try:
        factory, _ = BACKENDS[name]
    except KeyError:
        raise UserError(f"unknown backend '{name}' (use {' or '.join(sorted(BACKENDS))})") from None
    return factory(**settings)
