"""The report's cable snapshots after a cable break (docs/faults.md, "Report"): /tow/cable/points
still starts with P, but the cable no longer reaches it, so the snapshot draws the free chain
as it is, without a line from P to its free end; before the break the cable hangs from P."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tow_sim.analysis import plots  # noqa: E402
from tow_sim.analysis.run import Run  # noqa: E402


def _run(summary):
    P = np.array([0.0, 0.0, -1000.0])
    chain = np.array([[-10.0, 0.0, 5.0], [-20.0, 0.0, 10.0], [-30.0, 0.0, 20.0]])
    pts0 = np.vstack([P, P + chain])                           # attached: P, then down the cable
    pts1 = np.vstack([P, P + chain + [-40.0, 0.0, 30.0]])      # broken: P, then the free chain
    return Run(bag="x.mcap", summary=summary, cable_t=np.array([0.0, 2.0]), cable_points=[pts0, pts1])


def _lines(run):
    fig, ax = plt.subplots()
    plots._cable_projection(run, [(ax, 0, 2)], plots._AX_NAMES, 2)
    out = [(ln.get_xdata().copy(), ln.get_label()) for ln in ax.get_lines() if ln.get_linestyle() == "-"]
    plt.close(fig)
    return out


def test_snapshot_after_the_break_draws_the_free_chain_only():
    for summary in ({"events": [{"t": 1.0, "kind": "break", "n_after": 4, "momentum_change_Ns": 0.0}]},
                    {"faults": [{"id": "b", "target": "cable", "kind": "break", "activated_s": 1.0}]}):
        (x0, l0), (x1, l1) = _lines(_run(summary))
        assert x0[0] == 0.0 and len(x0) == 4                    # from P
        assert len(x1) == 3 and x1[0] == -50.0 and "free chain" in l1   # the free end first, no P


def test_unbroken_cable_snapshots_start_at_P():
    for (x, lab) in _lines(_run({"events": [{"t": 0.5, "kind": "split", "n_after": 4}]})):
        assert x[0] == 0.0 and len(x) == 4 and "free" not in lab
