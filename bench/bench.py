"""encspeed benchmark: speed and memory as ratios measured in one run (`make bench`).

(a) in-process throughput of the whole pipeline (read, levels, comparator, edges, every
    estimator, the reference run) against a floor: one numpy pass that reads the same file,
    thresholds it and takes the difference;
(b) the pipeline against a plain per-sample Python loop (comparator and synchronized state
    machine: a straightforward port of the paper's Simulink model);
(c) whole-process time of `encspeed estimate --method all` and `encspeed --help` against
    `python -c "import numpy"`;
(d) peak resident memory of `encspeed estimate` on a 1-hour capture (360 M samples);
(e) a sweep of 43 captures with --jobs 1 against --jobs 2;
(f) a sweep of many small captures (600 of 2e4 samples) writing rows as CSV, JSON and HDF5
    against the same sweep without -o: paired, interleaved runs (none, csv, json, h5, none,
    ...), the ratio of medians, the worst format against the target;
(g) the sweep of (e) on a local Dask cluster of 2 workers (--scheduler local:2, cluster start
    included) against --jobs 2, interleaved.
Medians of several runs. Writes bench/results.json and prints a table.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")
PY = sys.executable
ENCSPEED = [PY, "-m", "encspeed_cli"]
REPEAT = int(os.environ.get("BENCH_REPEAT", "5"))
HOUR_S = float(os.environ.get("BENCH_LONG_S", "3600"))
SMALL = int(os.environ.get("BENCH_SMALL", "600"))
TARGETS = {"a": ("<=", 3.0), "b": (">=", 100.0), "c": ("<=", 1.5), "d": ("<", 400.0),
           "e": (">=", 1.7), "f": ("<=", 1.2), "g": ("<=", 1.3)}


def median_time(fn, repeat=REPEAT):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def run(*args):
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def peak_rss_mb(args):
    """Run a command; its wall time (s) and peak resident memory (MB)."""
    t = time.perf_counter()
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    if status != 0:
        raise RuntimeError(proc.stderr.read().decode())
    return time.perf_counter() - t, usage.ru_maxrss / 1024.0


def make_data():
    os.makedirs(DATA, exist_ok=True)
    ten = os.path.join(DATA, "capture_12V.mat")
    if not os.path.exists(ten):
        run(*ENCSPEED, "simulate", "-o", ten, "--voltage", "12", "--seed", "7")
    sweep = os.path.join(DATA, "sweep43")
    if not os.path.isdir(sweep) or len(os.listdir(sweep)) < 86:
        run(*ENCSPEED, "simulate", "-o", sweep, "--voltages", "3:24:0.5", "--force")
    long = os.path.join(DATA, f"long_{int(HOUR_S)}s.h5")
    if not os.path.exists(long):
        print(f"making a {HOUR_S:g} s capture (once) ...", flush=True)
        run(*ENCSPEED, "simulate", "-o", long, "--voltage", "12", "--duration", f"{HOUR_S}s")
    return ten, sweep, long


def make_small():
    """SMALL captures of 0.2 s (2e4 samples) in one folder, made once."""
    from encspeed_cli import simulate as sim

    folder = os.path.join(DATA, f"small{SMALL}")
    os.makedirs(folder, exist_ok=True)
    for i in range(SMALL):
        path = os.path.join(folder, f"c{i:05d}_{3 + i % 20}V.mat")
        if not os.path.exists(path):
            sim.write(path, sim.Model(profile="constant:5", duration_s=0.2, seed=i))
    return folder


def output_cost(folder):
    """(f): the sweep of the small captures with and without -o, runs interleaved."""
    import tempfile

    base = [*ENCSPEED, "sweep", folder, "--pul", "160", "--dt", "1ms,10ms", "-k", "1,40",
            "--jobs", "2"]
    times = {k: [] for k in ("none", "csv", "json", "h5")}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(max(1, REPEAT // 2)):
            for kind in times:
                out = [] if kind == "none" else ["-o", os.path.join(tmp, f"rows.{kind}"),
                                                 "--force"]
                t = time.perf_counter()
                subprocess.run([*base, *out], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)  # exit 1 would be a failed capture
                times[kind].append(time.perf_counter() - t)
    none = statistics.median(times["none"])
    ratios = {k: statistics.median(v) / none for k, v in times.items() if k != "none"}
    return {"captures": SMALL, "none_s": none, "ratios": ratios,
            "spread_s": {k: max(v) - min(v) for k, v in times.items()},
            "worst": max(ratios.values())}


def plain_loop(x, lo, hi, D):
    """Per-sample Python: hysteresis comparator, rising edges, synchronized state machine."""
    state = x[0] > 0.5 * (lo + hi)
    Cep = Cdt = Nep = 0
    waiting, clock, started = True, 0, False
    out = []
    for i, v in enumerate(x):
        pulse = False
        if state and v < lo:
            state = False
        elif not state and v > hi:
            state, pulse = True, True
        if pulse and not waiting:
            Cep += 1
        if i - clock == D:
            if Cep > 0:
                Nep = Cep
            Cep, Cdt, clock, waiting = 0, Cdt + 1, i, True
        if pulse and waiting:
            if started:
                out.append((i, Nep, Cdt))
            started, Cdt, clock, waiting, Cep = True, 0, i, False, Cep + 1
    return out


class Relay:
    """Simulink's Relay block: a comparator with hysteresis."""

    def __init__(self, lo, hi, state):
        self.lo, self.hi, self.state = lo, hi, state

    def step(self, v):
        if self.state and v < self.lo:
            self.state = False
        elif not self.state and v > self.hi:
            self.state = True
        return self.state


class RisingEdge:
    def __init__(self, state):
        self.prev = state

    def step(self, u):
        out = u and not self.prev
        self.prev = u
        return out


class Counter:
    def __init__(self):
        self.value = 0

    def step(self, inc, reset):
        if reset:
            self.value = 0
        if inc:
            self.value += 1
        return self.value


class Hold:
    def __init__(self):
        self.value = 0

    def step(self, u, latch):
        if latch:
            self.value = u
        return self.value


def simulink_port(x, lo, hi, D, omega_lim):
    """The paper's Fig. 4 block diagram, one block call per sample: relay, edge detector,
    pulse counter and hold (Cep, Nep), dt clock, tick counter and hold (Cdt, Ndt), and the
    harmonic output computed every step."""
    relay = Relay(lo, hi, x[0] > 0.5 * (lo + hi))
    edge = RisingEdge(relay.state)
    cep, cdt, nep, ndt = Counter(), Counter(), Hold(), Hold()
    clock, waiting, out = 0, True, []
    for i, v in enumerate(x):
        pulse = edge.step(relay.step(v))
        cep.step(pulse and not waiting, False)
        tick = i - clock == D
        if tick:
            nep.step(cep.value, cep.value > 0)
            cep.step(False, True)
            cdt.step(True, False)
            clock, waiting = i, True
        sync = pulse and waiting
        ndt.step(cdt.value, sync)
        if sync:
            cdt.step(False, True)
            cep.step(True, False)
            clock, waiting = i, False
        up = nep.value / max(ndt.value, 1) * omega_lim
        low = ((nep.value - 1) / max(ndt.value, 1) if nep.value >= 2
               else 1 / (max(ndt.value, 1) + 1)) * omega_lim
        out.append(2 * up * low / (up + low) if up + low else 0.0)
    return out


def main():
    from encspeed_cli.analysis import Settings, estimate_capture
    from encspeed_cli.io import read_capture

    ten, sweep_dir, long = make_data()
    results = {"machine": {"cpu": _cpu(), "cores": os.cpu_count(), "python": platform.python_version(),
                           "numpy": np.__version__, "platform": platform.platform(),
                           "load_1min": os.getloadavg()[0]},
               "repeat": REPEAT}
    settings = Settings(pul=160, dt=1e-3)
    n = read_capture(ten).n

    def floor():
        cap = read_capture(ten)
        x = np.asarray(cap.channels[0].raw)
        return int(np.count_nonzero(np.diff((x > 256).view(np.int8))))

    def pipeline():
        return estimate_capture(read_capture(ten), settings, keep=False)

    floor(), pipeline()  # warm the page cache and the imports
    t_floor, t_pipe = median_time(floor), median_time(pipeline)
    results["a"] = {"floor_s": t_floor, "pipeline_s": t_pipe, "samples": n,
                    "pipeline_msamples_per_s": n / t_pipe / 1e6, "ratio": t_pipe / t_floor}

    cap = read_capture(ten)
    x = cap.channels[0].volts().tolist()
    t0 = time.perf_counter()
    plain_loop(x, 2.25, 2.75, 100)
    t_loop = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulink_port(x, 2.25, 2.75, 100, 6.25)
    t_port = time.perf_counter() - t0
    results["b"] = {"loop_s": t_loop, "simulink_port_s": t_port, "pipeline_s": t_pipe,
                    "speedup": t_port / t_pipe, "speedup_vs_minimal_loop": t_loop / t_pipe,
                    "floor_vs_minimal_loop": t_loop / t_floor}

    t_numpy = median_time(lambda: run(PY, "-c", "import numpy"))
    t_help = median_time(lambda: run(*ENCSPEED, "--help"))
    t_est = median_time(lambda: run(*ENCSPEED, "estimate", ten, "--pul", "160", "--dt", "1ms",
                                    "--method", "all", "--format", "json"))
    results["c"] = {"import_numpy_s": t_numpy, "help_s": t_help, "estimate_s": t_est,
                    "help_ratio": t_help / t_numpy, "estimate_ratio": t_est / t_numpy}

    wall, rss = peak_rss_mb([*ENCSPEED, "estimate", long, "--pul", "160", "--dt", "1ms",
                             "--method", "all", "--format", "json"])
    _, rss_small = peak_rss_mb([*ENCSPEED, "estimate", ten, "--pul", "160", "--dt", "1ms",
                                "--method", "all", "--format", "json"])
    long_n = int(HOUR_S * 100_000)
    results["d"] = {"duration_s": HOUR_S, "samples": long_n, "wall_s": wall, "peak_rss_mb": rss,
                    "msamples_per_s": long_n / wall / 1e6, "peak_rss_10s_capture_mb": rss_small}

    args = [*ENCSPEED, "sweep", sweep_dir, "--pul", "160", "--dt",
            "1ms,2ms,5ms,10ms,20ms,50ms,100ms", "-k", "1,40", "--method", "all"]
    t1 = median_time(lambda: run(*args, "--jobs", "1"), repeat=max(1, REPEAT // 2))
    t2 = median_time(lambda: run(*args, "--jobs", "2"), repeat=max(1, REPEAT // 2))
    from encspeed_cli import sweep as sw

    plan = sw.Plan(Settings(pul=160, dt=1e-3), dts=(1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1),
                   ks=(1, 40))
    captures = sw.collect([sweep_dir])
    i1 = median_time(lambda: sw.sweep(captures, plan, jobs=1), repeat=max(1, REPEAT // 2))
    i2 = median_time(lambda: sw.sweep(captures, plan, jobs=2), repeat=max(1, REPEAT // 2))
    results["e"] = {"captures": 43, "jobs1_s": t1, "jobs2_s": t2, "speedup": t1 / t2,
                    "in_process_jobs1_s": i1, "in_process_jobs2_s": i2,
                    "in_process_speedup": i1 / i2}

    results["f"] = output_cost(make_small())
    jobs2, dask2 = [], []
    for _ in range(max(1, REPEAT // 2)):  # interleaved: jobs, dask, jobs, dask ...
        for times, extra in ((jobs2, ["--jobs", "2"]), (dask2, ["--scheduler", "local:2"])):
            t = time.perf_counter()
            run(*args, *extra)
            times.append(time.perf_counter() - t)
    results["g"] = {"jobs2_s": statistics.median(jobs2), "dask2_s": statistics.median(dask2),
                    "ratio": statistics.median(dask2) / statistics.median(jobs2)}
    measured = {"a": results["a"]["ratio"], "b": results["b"]["speedup"],
                "c": results["c"]["help_ratio"], "d": results["d"]["peak_rss_mb"],
                "e": results["e"]["speedup"], "f": results["f"]["worst"],
                "g": results["g"]["ratio"]}
    results["targets"] = {}
    for key, (op, target) in TARGETS.items():
        ok = measured[key] <= target if op == "<=" else measured[key] >= target if op == ">=" \
            else measured[key] < target
        results["targets"][key] = {"measured": measured[key], "target": f"{op} {target:g}",
                                   "met": bool(ok)}
    with open(os.path.join(HERE, "results.json"), "w") as f:
        json.dump(results, f, indent=2)
    print(table(results))


def table(r):
    t = r["targets"]
    rows = [
        ("(a) pipeline / floor, 10 s capture, --method all", f"{r['a']['ratio']:.2f}x",
         f"{r['a']['pipeline_s'] * 1e3:.0f} ms vs {r['a']['floor_s'] * 1e3:.0f} ms, "
         f"{r['a']['pipeline_msamples_per_s']:.0f} MS/s", t["a"]),
        ("(b) per-sample Simulink-style port / pipeline", f"{r['b']['speedup']:.0f}x",
         f"{r['b']['simulink_port_s']:.2f} s vs {r['b']['pipeline_s'] * 1e3:.0f} ms; a minimal "
         f"loop (no blocks) takes {r['b']['loop_s']:.2f} s, {r['b']['speedup_vs_minimal_loop']:.0f}x "
         f"the pipeline and {r['b']['floor_vs_minimal_loop']:.1f}x the floor", t["b"]),
        ("(c) encspeed --help / import numpy", f"{r['c']['help_ratio']:.2f}x",
         f"{r['c']['help_s'] * 1e3:.0f} ms vs {r['c']['import_numpy_s'] * 1e3:.0f} ms; "
         f"estimate --method all {r['c']['estimate_s'] * 1e3:.0f} ms "
         f"({r['c']['estimate_ratio']:.1f}x)", t["c"]),
        (f"(d) peak RSS, {r['d']['duration_s']:g} s capture", f"{r['d']['peak_rss_mb']:.0f} MB",
         f"{r['d']['wall_s']:.0f} s, {r['d']['msamples_per_s']:.0f} MS/s; 10 s capture "
         f"{r['d']['peak_rss_10s_capture_mb']:.0f} MB", t["d"]),
        ("(e) sweep of 43 captures, jobs 1 / jobs 2", f"{r['e']['speedup']:.2f}x",
         f"{r['e']['jobs1_s']:.2f} s vs {r['e']['jobs2_s']:.2f} s whole process; in process "
         f"{r['e']['in_process_jobs1_s']:.2f} s vs {r['e']['in_process_jobs2_s']:.2f} s "
         f"({r['e']['in_process_speedup']:.2f}x)", t["e"]),
    ]
    f = r["f"]
    rows.append((f"(f) sweep of {f['captures']} small captures, with -o / without",
                 f"{f['worst']:.2f}x", ", ".join(f"{k} {v:.2f}x" for k, v in f["ratios"].items())
                 + f"; {f['none_s']:.2f} s without", t["f"]))
    g = r["g"]
    rows.append(("(g) the sweep of (e) on a local Dask cluster / --jobs 2", f"{g['ratio']:.2f}x",
                 f"{g['dask2_s']:.2f} s vs {g['jobs2_s']:.2f} s, the cluster's start included",
                 t["g"]))
    m = r["machine"]
    lines = [f"machine: {m['cpu']}, {m['cores']} cores, load {m.get('load_1min', 0):.2f}, "
             f"Python {m['python']}, numpy {m['numpy']}",
             "", "| measurement | result | detail | target |", "|---|---|---|---|"]
    for name, value, detail, target in rows:
        lines.append(f"| {name} | {value} | {detail} | {target['target']} "
                     f"{'met' if target['met'] else 'MISSED'} |")
    return "\n".join(lines)


def _cpu():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


if __name__ == "__main__":
    main()
