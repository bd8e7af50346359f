"""The stages as separate processes that talk over Zenoh (``stargazer node ...``).

Four nodes share one key-expression prefix (``--prefix``, default ``stargazer/default``); the
topics and payloads are listed in :data:`~stargazer.session.nodes.transport.TOPICS` and in
``stargazer/session/nodes/NODES.md``::

    bus = ZenohBus(prefix="stargazer/lab1", listen=["tcp/127.0.0.1:7447"])
    SensorsNode(bus, ScenarioSource("smoke")).run()           # -> instructor, clock
    DirectorNode(bus, tree="trees/stargazer.yaml").run()      # instructor -> cues, tick, shot, plan
    RobotNode(bus, backend=PyBulletBackend()).run()           # plan -> 1 kHz smoother -> robot/state
    MonitorNode(bus, port=8080).run()                         # tick, shot, cues -> web page -> control

The director node *is* the in-process :class:`~stargazer.session.session.Session`, with three
of its stages swapped: its source reads the ``instructor`` topic (:class:`BusSource`), its
monitor writes the bus (:class:`BusMonitor`), and its planner publishes every solution on
``plan`` (:class:`PublishingPlanner`).  Its own smoother is a *shadow* of the robot's
(:class:`ShadowBackend`), so the planner starts from the commanded state exactly as it does in
process.  In **lockstep** mode (the default for a scenario) the sensors node stamps frames with
scenario time and closes every director tick with a ``clock`` message; the director ticks only
once it has every frame of that tick, in order, so its shot decisions equal the in-process
run's, however slow or fast either side is.

The robot node runs the jerk-limited smoother, the safety gate and the backend at 1 kHz on
the wall clock toward the latest ``plan``.  If no plan arrives for ``plan_timeout`` seconds
(the director was killed, the network went away) or the director asks it to hold, it brakes to
rest along a jerk-limited path (:meth:`JointSmoother.stop`), and resumes when plans return.
A plan's age is counted in the robot's own samples since it arrived, so a stall of the robot
loop itself (a loaded machine, a slow first call) is not mistaken for a silent director.

Off loopback the nodes run secured (:mod:`~stargazer.session.nodes.security`): Zenoh TLS with
mutual authentication, one certificate per role, and access rules by which only the director's
identity may put ``plan``::

    cred = security.load("certs", "robot")                 # made by: stargazer security init certs
    bus = ZenohBus(prefix="stargazer/lab1", listen=["tls/0.0.0.0:7447"], secure=cred)
"""

from .director import BusMonitor, BusSource, DirectorNode, PublishingPlanner, ShadowBackend
from .monitor import MonitorNode
from .robot import RobotConfig, RobotNode
from .sensors import SensorsNode

__all__ = ["BusMonitor", "BusSource", "DirectorNode", "MonitorNode", "PublishingPlanner", "RobotConfig", "RobotNode",
           "SensorsNode", "ShadowBackend"]
