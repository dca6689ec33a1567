"""Run every benchmark and print its figures (`make bench`).  Benchmarks print; they never assert.

  validation_figures.py plant validation figures (pendulum, energy, equilibrium, reference)
  bench_plant.py        us per derivative / RK4 step, real-time factor vs n, start-up costs
  bench_recording.py    us per tick of the bag recording paths
  bench_closedloop.py   us per tick by stage of the headless closed loop, Case 1 real-time factor
  bench_moordyn.py      tow_sim vs MoorDyn at matched accuracy (--quick here; run it alone for the full table)
  bench_crumpled_cable.py  flutter of a crumpled cable, tow_sim vs MoorDyn (--quick here)
  bench_deployment.py   slack deployment over SKA engagement times, Theta_T vs segment length, flutter
  bench_faults.py       fault machinery cost, the shipped fault scenarios' figures, Dryden turbulence on Case 1
  bench_campaign.py     campaign engine: per-run overhead, 2-worker throughput, worker memory (--quick here)
  bench_network.py      lockstep SIL real-time factor, start-up time, real-time jitter (if present)
"""
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
RUNS = [["validation_figures.py"], ["bench_plant.py"], ["bench_recording.py"], ["bench_closedloop.py"], ["bench_moordyn.py", "--quick"],
        ["bench_crumpled_cable.py", "--quick"], ["bench_deployment.py"], ["bench_faults.py"],
        ["bench_campaign.py", "--quick"], ["bench_network.py"]]

rc = 0
for args in RUNS:
    path = os.path.join(HERE, args[0])
    if not os.path.exists(path):
        print(f"== {args[0]}: not in this build")
        continue
    print(f"== {' '.join(args)}", flush=True)
    r = subprocess.run([sys.executable, path, *args[1:]])
    if r.returncode != 0:
        print(f"== {args[0]} exited {r.returncode}")
        rc = 1
sys.exit(rc)
