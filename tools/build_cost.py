#!/usr/bin/env python3
"""What a package adds to a cold build of the test suite, on an idle machine with N cores.

Input: cargo's unit graph of `cargo test --workspace --no-run` (`--unit-graph`) and the CPU time
(user + sys) of every rustc run of one cold build of the same command, logged by
tools/rustc-cpu-time.sh. CPU time barely moves with the load of a shared machine, wall time does;
so the build is list-scheduled on N cores with those times (longest remaining path first, as
cargo's queue does; a unit starts when all its dependencies are done, so cargo's pipelining on
metadata is ignored, which lengthens both schedules alike) with and without the units only
`--without` needs (the package's own units and the dependencies no other unit reaches).
Doctests are not built by `--no-run` and are left out; build scripts' runs count 0.5 s each.

    tools/build_cost.py --unit-graph U.json --cpu-log cpu.log --without nlslam-encoder [--cores 2]
"""
import argparse
import collections
import heapq
import json
import re
import sys


def package(unit):
    m = re.search(r"#(?:([^@]+)@)?([^#@]+)$", unit["pkg_id"])
    name = m.group(1) or unit["pkg_id"].split("/")[-1].split("#")[0]
    return name, m.group(2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--unit-graph", required=True)
    ap.add_argument("--cpu-log", required=True)
    ap.add_argument("--without", required=True, help="package whose exclusive units are removed")
    ap.add_argument("--cores", type=int, default=2)
    a = ap.parse_args()
    try:
        units = json.load(open(a.unit_graph))["units"]
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"build_cost: {a.unit_graph}: not a cargo unit graph ({e})")
    cpu = collections.defaultdict(list)
    for line in open(a.cpu_log):
        p = line.split()
        if len(p) != 7:
            continue
        cpu[(p[0], p[1], p[2], "test" in p[3])].append(float(p[4]) + float(p[5]))
    pk = [package(u)[0] for u in units]
    dur, missing = [], []
    for u in units:
        name, ver = package(u)
        if u["mode"] == "doctest":
            dur.append(0.0)
            continue
        if u["mode"] == "run-custom-build":
            dur.append(0.5)
            continue
        crate = u["target"]["name"].replace("-", "_")
        if "custom-build" in u["target"]["kind"]:
            crate = "build_script_build"
        times = cpu.get((name, ver, crate, u["mode"] == "test"))
        if not times:
            missing.append(f"{name} {ver} {crate} {u['mode']}")
        dur.append(max(times) if times else 0.0)
    if missing:
        sys.exit(f"build_cost: {len(missing)} units without a CPU time in {a.cpu_log}, e.g. {missing[:3]}")
    deps = [{d["index"] for d in u["dependencies"]} for u in units]

    roots = {i for i in range(len(units)) if pk[i] == a.without}
    if not roots:
        sys.exit(f"build_cost: --without {a.without}: no such package in the unit graph")
    needed_by_root, stack = set(), list(roots)
    while stack:
        i = stack.pop()
        if i not in needed_by_root:
            needed_by_root.add(i)
            stack += deps[i]
    reached_otherwise, stack = set(), [i for i in range(len(units)) if i not in needed_by_root]
    while stack:
        i = stack.pop()
        if i not in reached_otherwise:
            reached_otherwise.add(i)
            stack += [j for j in deps[i] if j not in roots]
    exclusive = (needed_by_root - reached_otherwise) | roots

    def schedule(drop):
        live = [i for i in range(len(units)) if i not in drop]
        need = {i: deps[i] - drop for i in live}
        users = collections.defaultdict(list)
        for i in live:
            for j in need[i]:
                users[j].append(i)
        tail = {}  # longest path from a unit's start to the end of the build, memoised

        def path(i):
            todo = [i]
            while todo:
                k = todo[-1]
                pending = [u for u in users[k] if u not in tail]
                if pending:
                    todo += pending
                    continue
                todo.pop()
                tail[k] = dur[k] + max((tail[u] for u in users[k]), default=0.0)
            return tail[i]

        left = {i: len(need[i]) for i in live}
        ready = [(-path(i), i) for i in live if left[i] == 0]
        heapq.heapify(ready)
        running, t, done = [], 0.0, 0
        while done < len(live):
            while ready and len(running) < a.cores:
                _, i = heapq.heappop(ready)
                heapq.heappush(running, (t + dur[i], i))
            t, i = heapq.heappop(running)
            done += 1
            for u in users[i]:
                left[u] -= 1
                if left[u] == 0:
                    heapq.heappush(ready, (-path(u), u))
        return t, max(path(i) for i in live), sum(dur[i] for i in live)

    with_t, with_cp, with_cpu = schedule(set())
    wo_t, wo_cp, wo_cpu = schedule(exclusive)
    top = sorted(((dur[i], pk[i]) for i in exclusive), reverse=True)[:6]
    print(f"units: {len(units)}; only for {a.without}: {len(exclusive)} "
          f"({sum(dur[i] for i in exclusive):.0f} s CPU; largest: "
          + ", ".join(f"{n} {d:.0f} s" for d, n in top) + ")")
    print(f"{a.cores} cores, with {a.without}: {with_t:.0f} s (CPU {with_cpu:.0f} s, critical path {with_cp:.0f} s)")
    print(f"{a.cores} cores, without: {wo_t:.0f} s (CPU {wo_cpu:.0f} s, critical path {wo_cp:.0f} s)")
    print(f"added by {a.without}: {with_t - wo_t:.0f} s")


if __name__ == "__main__":
    main()
