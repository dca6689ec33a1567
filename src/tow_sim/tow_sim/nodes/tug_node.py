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
from types import SimpleNamespace

from .common import (Every, Runtime, load_cfg, n_ticks, plant_time, run_main, tick_index, tug_cdr,
                     tug_samples)


def main(argv=None) -> int:
    return run_main(lambda: _main(argv))


def _main(argv) -> int:
    rt = Runtime("tug", argv)
    from tow_msgs_py import fastcdr as X
    from tow_msgs_py import fastcdr_decode as D
    from tow_msgs_py import topics as TP

    from ..core.atmosphere import G0
    from ..core.tug import Tug
    from .common import network_cfg

    cfg = load_cfg(rt)
    net = network_cfg(cfg)
    rate = cfg.sim.control_rate_hz
    last = n_ticks(cfg)
    tug = Tug(cfg.tug, G0)
    every_state = Every(cfg.record.state_rate_hz, rate)
    every_diag = Every(net.diagnostics_rate_hz, rate)
    for t in TP.published_by("tug"):
        rt.publisher(t)
    st = SimpleNamespace(next_k=0, done=False, skipped=0)

    def on_clock(msg):
        t_ns = D.decode_header_stamp_ns(msg)
        k = tick_index(t_ns, rate)
        if k < st.next_k or k > last:
            return
        st.skipped += k - st.next_k
        rt.sim_ns = t_ns
        if every_state(k):
            for topic, data in tug_cdr(tug.state(plant_time(cfg, k)), t_ns):
                rt.publish(topic, data)
        if k < last:
            rt.publish(TP.TUG_TRAJECTORY, X.tow_point_trajectory_cdr(t_ns, tug_samples(tug, cfg, k)))
        if every_diag(k):
            rt.diag("OK", "running", {"tick": k, "skipped_ticks": st.skipped})
        st.next_k = k + 1
        if k >= last:
            st.done = True

    rt.subscription(TP.CLOCK, on_clock, raw=True)
    # the tug core's numba kernels are loaded from the cache on their first call (~0.3 s):
    # during start-up, not at tick 0 (the plant would wait for it); pure functions of t
    X.tow_point_trajectory_cdr(0, tug_samples(tug, cfg, 0))
    tug_cdr(tug.state(plant_time(cfg, 0)), 0)
    rt.start()
    if not rt.wait_ready():
        return rt.finish(0, interrupted=True)
    rt.spin_until(lambda: st.done, None)
    return rt.finish(0, ticks=st.next_k, skipped_ticks=st.skipped, interrupted=not st.done)


if __name__ == "__main__":
    sys.exit(main())
