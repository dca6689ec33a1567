"""tow_bench_node: the bench's nodes composed in ONE process (``network.composition: bench``).

The plant, tug, sensors and recorder stay separate rclpy nodes - the same names, topics, QoS,
DDS and the same node classes (tow_sim.nodes.*) as with one process each - but share one
process, one rclpy context and one executor (ROS 2 manual composition in rclpy: several Node
objects, one executor; with ``network.executor: waitset`` one wait set over every node's
subscriptions).  The plant drives the loop; its waits serve every node's callbacks, so a tick's
messages between these nodes cost no process switch.  The autopilot (or an external flight
computer) stays in its own process.

Life: every node is configured and warmed up, then one start, one ``ready`` per node, one
``go``; the plant runs the scenario; then, in the order the launcher expects them, the ``done``
of the plant, the tug and the sensors (each once its last tick is served, or when the launcher
stops it by name: ``stop tow_tug``), and the recorder's once it holds what the launcher
``expect``-s; then the process waits for ``exit``.  A signal stops every node of the process.

Run:  tow_bench_node plant tug sensors recorder --ros-args --params-file DIR/params/bench.yaml
(the params file has one section per node name, written by the launcher).
"""
from __future__ import annotations

import sys

from tow_runtime import process as PR
from tow_runtime.node import Host, Runtime
from tow_runtime.process import fail, run_main
from tow_runtime.protocol import NAMES

from .plant_node import PlantNode
from .recorder_node import RecorderNode
from .sensors_node import SensorsNode
from .tug_node import TugNode

#: the roles a bench process may hold, in the order they are created (= the order their
#: subscriptions are served in one drain of the wait set): the sensors before the tug, so that
#: the truth -> sensors -> flight computer chain of a tick goes on first and the tug's
#: trajectory (needed only at the end of the tick) and the recorder's takes overlap with the
#: flight computer's work
CLASSES = {"plant": PlantNode, "sensors": SensorsNode, "tug": TugNode, "recorder": RecorderNode}


def roles_of(argv: list) -> list:
    """The role arguments before ``--ros-args``."""
    args = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    roles = [a for a in args if not a.startswith("-")]
    bad = [r for r in roles if r not in CLASSES]
    if bad or "plant" not in roles or "recorder" not in roles:
        fail(f"tow_bench_node: roles among {list(CLASSES)}, with plant and recorder (got {roles})")
    return [r for r in CLASSES if r in roles]


def run(argv=None) -> int:
    argv = list(sys.argv if argv is None else argv)
    roles = roles_of(argv)
    host = Host(argv)
    PR.DEFAULT_NODE[0] = None        # every control line names its node
    nodes = {}
    for r in roles:
        with PR.acting_as(_name(CLASSES[r].ROLE)):
            nodes[r] = CLASSES[r](Runtime(CLASSES[r].ROLE, argv, CLASSES[r].PARAMS, host=host))
    plant, rec = nodes["plant"], nodes["recorder"]
    # what each node does runs as that node (PR.acting_as): a fail() or an exception of its
    # code names it, not the process's first node
    try:
        for n in nodes.values():
            with PR.acting_as(n.rt.name):
                n.configure()
        for n in nodes.values():
            with PR.acting_as(n.rt.name):
                n.warm_up()
        host.start()
        ran = host.wait_ready()
        for n in nodes.values():
            n.ran = ran
        if ran:
            with PR.acting_as(plant.rt.name):
                plant.run()
        # the done of every node but the recorder: the plant's now, the others' once their
        # last tick is served (they keep serving the recorder meanwhile) or they are stopped
        for r, n in nodes.items():
            if n is rec:
                continue
            with PR.acting_as(n.rt.name):
                if ran and n is not plant:
                    n.rt.spin_until(lambda n=n: n.finished, None)
                fields = n.summary(ran)
                if not ran:
                    fields = {**fields, "interrupted": True}
                n.rt.report_done(**fields)
        if ran:
            with PR.acting_as(rec.rt.name):
                rec.run()                # until stopped or the launcher's 'expect' is satisfied
    finally:
        with PR.acting_as(rec.rt.name):
            rec.close()
    n_signals = host.signal_count
    with PR.acting_as(rec.rt.name):
        fields = rec.summary(ran)
        if not ran:
            fields = {**fields, "interrupted": True}
        rec.rt.report_done(**fields)
    return host.exit_after_done(0, n_signals)


def _name(role: str) -> str:
    return NAMES.get(role, role)


def main(argv=None) -> int:
    return run_main(lambda: run(argv))


if __name__ == "__main__":
    sys.exit(main())
