"""The same solve on the main thread and on a worker thread, quiet or under load.

The window solves on a worker thread, the command line on the main thread; with numba's
parallel regions the two once differed by 10x on a busy machine. This prints, for the
8-camera real case of the README (Division A, fov 70 x 55, k = 2, heights 3.5-6 m, two
trusses at 5 m; 16 restarts, seed 0), the wall time of ``usecases.solve_steps`` run to its
end on the main thread, on a ``threading.Thread`` and on a ``QThread`` (as the window's
worker), in turn, medians and the ratio
pair by pair, with the restarts on ``--threads`` threads (default: as camplan chooses) and
``--busy N`` busy background processes (each a loop on one core) for the measurement.
Compilation is kept out (one solve first, reported apart).

    python benchmarks/bench_load.py [--busy 2] [--runs 5] [--threads N]
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import subprocess
import sys
import threading
import time

CASE = (
    "optimize --preset ssl-div-a --height 6000 --cameras 8 --fov 70,55 --resolution 1920,1200 "
    "--coverage 2 --height-range 3500,6000 --truss=-6000,-2500,6000,-2500,5000 "
    "--truss=-6000,2500,6000,2500,5000"
).split()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--busy", type=int, default=0, help="busy background processes")
    ap.add_argument("--runs", type=int, default=5, help="pairs of solves (main, worker)")
    ap.add_argument("--threads", type=int, default=None, help="CAMPLAN_THREADS for the solve")
    args = ap.parse_args()
    if args.threads is not None:
        os.environ["CAMPLAN_THREADS"] = str(args.threads)

    from camplan.core import usecases
    from camplan.core.cli.args import plan_from_args
    from camplan.core.cli.parser import build_parser
    from camplan.core.solver import solver_threads

    ns = build_parser().parse_args(CASE)
    plan, new_optic = plan_from_args(ns, io.StringIO())

    def solve() -> tuple[float, float]:
        t0 = time.perf_counter()
        gen = usecases.solve_steps(plan, ns.cameras, new_optic=new_optic)
        try:
            while True:
                next(gen)
        except StopIteration as stop:
            value = stop.value.result.value
        return time.perf_counter() - t0, value

    def on_worker() -> tuple[float, float]:
        got: list = []
        t = threading.Thread(target=lambda: got.append(solve()), name="worker")
        t.start()
        t.join()
        return got[0]

    from PySide6.QtCore import QCoreApplication, QThread

    app = QCoreApplication.instance() or QCoreApplication([])

    class Solve(QThread):  # as the window's worker (gui/worker.py) runs its job
        def run(self):
            self.got = solve()

    def on_qthread() -> tuple[float, float]:
        q = Solve()
        q.start()
        q.wait()
        app.processEvents()
        return q.got

    t0 = time.perf_counter()
    solve()
    first = time.perf_counter() - t0
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(args.busy)]  # fmt: skip
    try:
        time.sleep(0.5 if busy else 0)
        main_t, work_t, qt_t, values = [], [], [], set()
        for _ in range(args.runs):
            a, va = solve()
            b, vb = on_worker()
            c, vc = on_qthread()
            main_t.append(a)
            work_t.append(b)
            qt_t.append(c)
            values |= {round(va, 9), round(vb, 9), round(vc, 9)}
    finally:
        for p in busy:
            p.kill()
            p.wait()
    ratios = sorted(a / b for a, b in zip(main_t, work_t))
    q_ratios = sorted(a / c for a, c in zip(main_t, qt_t))
    print(
        f"{os.cpu_count()} cores, {args.busy} busy background process(es), restarts on "
        f"{solver_threads(16)} thread(s); first solve (compilation or cache load) {first:.2f} s"
    )
    print(f"main thread:   median {statistics.median(main_t):.2f} s  "
          f"(min {min(main_t):.2f}, max {max(main_t):.2f})")  # fmt: skip
    print(f"worker thread: median {statistics.median(work_t):.2f} s  "
          f"(min {min(work_t):.2f}, max {max(work_t):.2f})")  # fmt: skip
    print(f"QThread:       median {statistics.median(qt_t):.2f} s  "
          f"(min {min(qt_t):.2f}, max {max(qt_t):.2f})")  # fmt: skip
    print(f"main / worker, pair by pair: median {statistics.median(ratios):.3f} "
          f"(min {ratios[0]:.3f}, max {ratios[-1]:.3f})")  # fmt: skip
    print(f"main / QThread, pair by pair: median {statistics.median(q_ratios):.3f} "
          f"(min {q_ratios[0]:.3f}, max {q_ratios[-1]:.3f})")  # fmt: skip
    print(f"objective(s) of every solve: {sorted(values)}")


if __name__ == "__main__":
    main()
