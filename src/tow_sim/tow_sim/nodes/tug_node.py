"""tow_tug_node: the towing aircraft (motion prescribed a priori, Sec. II).

On each /clock tick t_k it evaluates the analytic tug core (``tow_sim.core.tug.Tug``, built from
the same config as the plant's) and publishes
  * /tug/odom stamped t_k (at record.state_rate_hz, like the headless runner), and
  * /tug/tow_point_trajectory stamped t_k: the tow point P (position, velocity, acceleration)
    at every integration stage time of the coming period [t_k, t_k+1] (``common.stage_times``),
    for k < the last tick.
The plant evaluates the same core itself and cross-checks these samples (they are exact).
Both messages are encoded by tow_msgs_py.fastcdr (the trajectory by ``tow_point_trajectory_cdr``,
the values of ``convert.tow_point_trajectory_msg``); /clock is a raw subscription decoded by
tow_msgs_py.fastcdr_decode.

Run alone:  tow_tug_node --ros-args --params-file DIR/params/tug.yaml
"""
from __future__ import annotations

import sys

from tow_msgs_py import fastcdr as X
from tow_msgs_py import fastcdr_decode as D
from tow_msgs_py import topics as TP
from tow_runtime.node import TowNode
from tow_runtime.process import die_by_fault
from tow_runtime.timing import Every, tick_index

from ..core.atmosphere import G0
from ..core.tug import Tug
from .common import load_cfg, n_ticks, network_cfg, plant_time, tug_cdr, tug_samples


class TugNode(TowNode):
    ROLE = "tug"
    #: a scheduled node.tug kill (docs/faults.md): its tick (-1 = none) and fault id
    PARAMS = {"kill_at_tick": -1, "kill_fault_id": ""}

    def configure(self) -> None:
        rt = self.rt
        self.cfg = cfg = load_cfg(rt)
        net = network_cfg(cfg)
        self.rate = cfg.sim.control_rate_hz
        self.last = n_ticks(cfg)
        self.tug = Tug(cfg.tug, G0)
        self.every_state = Every(cfg.record.state_rate_hz, self.rate)
        self.every_diag = Every(net.diagnostics_rate_hz, self.rate)
        self.next_k = 0
        self.skipped = 0
        self.kill_at = int(rt.p["kill_at_tick"])
        for t in TP.published_by("tug"):
            rt.publisher(t)
        rt.subscription(TP.CLOCK, self.on_clock, raw=True)

    def warm_up(self) -> None:
        # the tug core's numba kernels are loaded from the cache on their first call (~0.3 s):
        # during start-up, not at tick 0 (the plant would wait for it); pure functions of t
        X.tow_point_trajectory_cdr(0, tug_samples(self.tug, self.cfg, 0))
        tug_cdr(self.tug.state(plant_time(self.cfg, 0)), 0)

    def on_clock(self, msg) -> None:
        t_ns = D.decode_header_stamp_ns(msg)
        k = tick_index(t_ns, self.rate)
        if k < self.next_k or k > self.last:
            return
        self.on_tick(k, t_ns)

    def on_tick(self, k: int, t_ns: int) -> None:
        rt, cfg = self.rt, self.cfg
        self.skipped += k - self.next_k
        if rt.trace is not None:
            rt.trace.mark("in", k)
        rt.sim_ns = t_ns
        if 0 <= self.kill_at <= k:       # the scheduled kill: before tick k's odometry and trajectory
            die_by_fault(rt.p["kill_fault_id"], k, k / self.rate, rt.sent)
        if self.every_state(k):
            for topic, data in tug_cdr(self.tug.state(plant_time(cfg, k)), t_ns):
                rt.publish(topic, data)
        if k < self.last:
            rt.publish(TP.TUG_TRAJECTORY, X.tow_point_trajectory_cdr(t_ns, tug_samples(self.tug, cfg, k)))
        if rt.trace is not None:
            rt.trace.mark("out", k)
        if self.every_diag(k):
            rt.diag("OK", "running", {"tick": k, "skipped_ticks": self.skipped})
        self.next_k = k + 1
        if k >= self.last:
            self.finished = True

    def summary(self, ran: bool) -> dict:
        if not ran:
            return {}
        return {"ticks": self.next_k, "skipped_ticks": self.skipped, "interrupted": not self.finished}


main = TugNode.main


if __name__ == "__main__":
    sys.exit(main())
