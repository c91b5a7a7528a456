#!/usr/bin/env python3
"""The Python module's overhead over the library, with the C++ baseline measured in the same run
(bench_python_overhead, bench/python_overhead_bench.cpp). Speed targets of the issue:
  - a 200-point margin curve from Python within 5 % of the same curve in C++;
  - a 10,000-point Python sweep of the nominal margin (one call per natural frequency) no slower
    than 2x the same sweep in C++.
The workloads alternate between C++ and Python, and each figure is the best of its runs (the
machine is shared); the CPU time of each process is the fairer figure under load.

    build/bench/bench_python [--repeats 5] [--points 10000]
"""

import argparse
import json
import subprocess
import sys
import time

import numpy as np

import rths


def cpp(binary, mode, n):
    done = subprocess.run([binary, mode, str(n)], capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def timed(f):
    w0, c0 = time.perf_counter(), time.process_time()
    value = f()
    return time.perf_counter() - w0, time.process_time() - c0, value


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cpp", required=True, help="the bench_python_overhead executable")
    parser.add_argument("--repeats", type=int, default=5, help="runs of the 200-point curve on each side")
    parser.add_argument("--points", type=int, default=10000, help="natural frequencies of the sweep")
    parser.add_argument("--rounds", type=int, default=2, help="alternations of the C++ and Python sweeps")
    args = parser.parse_args()
    eq22 = rths.servo_preset("experimental")

    # The 200-point curve: `rths margin --servo-preset experimental --fn 0.1:20:200` (nominal,
    # robust with the paper weight, vertex bound, Edge Theorem, certified bounds).
    lib_w, lib_c, cmd_w, cmd_c, py_w, py_c = [], [], [], [], [], []
    for _ in range(args.repeats):
        c = cpp(args.cpp, "curve", 1)
        lib_w += c["library_wall_s"]
        lib_c += c["library_cpu_s"]
        cmd_w += c["command_wall_s"]
        cmd_c += c["command_cpu_s"]
        w, u, m = timed(lambda: rths.margin(eq22, fn="0.1:20:200"))
        py_w.append(w)
        py_c.append(u)
    same = abs(float(np.sum(m.nominal)) - c["nominal_sum"]) <= 1e-12 * c["nominal_sum"]
    print(f"200-point margin curve (Eq. 22, stiffness: nominal, robust, box margins), best of {args.repeats}, "
          f"same numbers as C++: {'yes' if same else 'NO'}")
    rows = [("C++ library (stability::ComputeMarginCurve)", min(lib_w), min(lib_c)),
            ("C++ command in-process (cli::RunInProcess)", min(cmd_w), min(cmd_c)),
            ("Python rths.margin(loop, fn='0.1:20:200')", min(py_w), min(py_c))]
    for name, w, u in rows:
        print(f"  {name:<50} {w:8.3f} s wall {u:8.3f} s CPU")
    print(f"  Python over the library: {100 * (min(py_c) / min(lib_c) - 1):+.1f} % CPU, {100 * (min(py_w) / min(lib_w) - 1):+.1f} % wall "
          f"(target < 5 %); over the command in-process: {100 * (min(py_c) / min(cmd_c) - 1):+.1f} % CPU")

    # The sweep: one call per natural frequency, `--no-parametric` (nominal and robust margins).
    fn = np.linspace(0.1, 20.0, args.points)
    lib_w, lib_c, cmd_w, cmd_c, py_w, py_c = [], [], [], [], [], []
    for _ in range(args.rounds):
        s = cpp(args.cpp, "sweep", args.points)
        lib_w += s["library_wall_s"]
        lib_c += s["library_cpu_s"]
        cmd_w += s["command_wall_s"]
        cmd_c += s["command_cpu_s"]
        w, u, nominal = timed(lambda: [rths.margin(eq22, fn=[f], no_parametric=True).nominal[0] for f in fn])
        py_w.append(w)
        py_c.append(u)
    same = abs(sum(nominal) - s["nominal_sum"]) <= 1e-12 * s["nominal_sum"]
    print(f"{args.points}-point sweep of the nominal margin, one call per natural frequency (nominal + robust), best of {args.rounds}, "
          f"same numbers as C++: {'yes' if same else 'NO'}")
    rows = [(f"C++ library, {args.points} calls", min(lib_w), min(lib_c)),
            (f"C++ command in-process, {args.points} calls", min(cmd_w), min(cmd_c)),
            (f"Python rths.margin(loop, fn=[f], no_parametric=True), {args.points} calls", min(py_w), min(py_c))]
    for name, w, u in rows:
        print(f"  {name:<70} {w:8.3f} s wall {u:8.3f} s CPU  ({1e6 * u / args.points:7.1f} us CPU per call)")
    print(f"  Python / C++ library: {min(py_c) / min(lib_c):.2f}x CPU, {min(py_w) / min(lib_w):.2f}x wall (target <= 2x); "
          f"Python / command in-process: {min(py_c) / min(cmd_c):.2f}x CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
