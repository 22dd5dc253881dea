"""encspeed benchmark: speed and memory as ratios measured in one run (`make bench`).

Every comparison is paired: the runs of A and B alternate (A B A B ...), and each result
gives the median, the spread (max - min) and, where a target says so, the fastest run of
each. The machine's core count and its load before and after are stated.

(a) in-process throughput of the whole pipeline (read, levels, comparator, edges, every
    estimator, the reference run) against a floor: one numpy pass that reads the same file,
    thresholds it and takes the difference;
(b) the pipeline against a plain per-sample Python loop (comparator and synchronized state
    machine: a straightforward port of the paper's Simulink model);
(c) whole-process time of `encspeed estimate --method all` and `encspeed --help` against
    `python -c "import numpy"`;
(d) peak resident memory of `encspeed estimate` on a 1-hour capture (360 M samples);
(e) sweeps of 20 captures of 1e6 and of 1e7 samples, --jobs 1 against --jobs 2, and --jobs 1
    against the sum of the single `estimate` runs of the same captures;
(f) a sweep of many small captures (600 of 2e4 samples) writing rows as CSV, JSON and HDF5
    against the same sweep without -o; and 6000 of them against 600;
(g) the 20 captures of 1e7 samples on a local Dask cluster of 2 workers (--scheduler
    local:2, cluster start included) against --jobs 2: the same rows, and the time;
(h) whole `encspeed estimate FILE --pul 160 --dt 1ms --method all --format json` against the
    minimal script bench/minimal.py (read, threshold, rising edges, one period estimator)
    on the same file: .mat and .h5 of 1e7 and 1e8 samples, CSV of 1e7 rows against a
    pandas `read_csv` script; the fastest of the interleaved runs each;
(i) peak memory of (h)'s runs: .h5 and MATLAB v7.3 at 1e7 and 1e8 samples (flat in the
    length), CSV in bytes per row;
(j) the moving path: `encspeed estimate` of a 300 s capture at 100 kS/s, 160 pulses, whose
    speed moves (a 20 +- 10 rev/s sine, and stop-and-go: 2 s moves at 20 rev/s, 3 s rests)
    against the same capture at a steady 20 rev/s, time and peak memory; and the sine against
    its own estimate with --reference-dt 2s (no track); the same for an hour of each (one run
    of each, the captures made once).
Writes bench/results.json and prints a table.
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

from peak import run_peak, run_peaks

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")
PY = sys.executable
ENCSPEED = [PY, "-m", "encspeed_cli"]
REPEAT = int(os.environ.get("BENCH_REPEAT", "5"))
HOUR_S = float(os.environ.get("BENCH_LONG_S", "3600"))
SMALL = int(os.environ.get("BENCH_SMALL", "600"))
TARGETS = {"a": ("<=", 3.0), "b": (">=", 100.0), "c": ("<=", 1.5), "d": ("<", 400.0),
           "e1e6": (">=", 1.7), "e1e7": (">=", 1.8), "e_sum": ("<=", 1.1),
           "f": ("<=", 1.2), "f_scale": ("<=", 11.0), "g": ("<=", 1.3),
           "h_mat_1e7": ("<=", 1.15), "h_mat_1e8": ("<=", 1.15), "h_h5_1e7": ("<=", 1.15),
           "h_h5_1e8": ("<=", 1.15), "h_csv_1e7": ("<=", 1.0),
           "i_flat": ("<=", 1.1), "i_csv": ("<=", 24.0),
           "j_sine_t": ("<=", 1.5), "j_stopgo_t": ("<=", 1.5), "j_sine_m": ("<=", 1.3),
           "j_stopgo_m": ("<=", 1.3), "j_track": ("<=", 2.0)}
TARGETS.update({f"{key}_hour": TARGETS[key] for key in ("j_sine_t", "j_stopgo_t", "j_sine_m",
                                                      "j_stopgo_m", "j_track")})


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
    """Run a command; its wall time (s) and peak resident memory (MB) (see peak.run_peak)."""
    code, wall, peak, errors = run_peak(args)
    if code != 0:
        raise RuntimeError(errors)
    return wall, peak


def tree_peak_mb(args) -> float:
    """The peak memory (MB) of a command and the processes it forks together, in a run of
    its own (the polling of every process costs CPU: it is not a timed run)."""
    code, _, _, tree, errors = run_peaks(args)
    if code != 0:
        raise RuntimeError(errors)
    return tree


def make_data():
    os.makedirs(DATA, exist_ok=True)
    ten = os.path.join(DATA, "capture_12V.mat")
    if not os.path.exists(ten):
        run(*ENCSPEED, "simulate", "-o", ten, "--voltage", "12", "--seed", "7")
    long = os.path.join(DATA, f"long_{int(HOUR_S)}s.h5")
    if not os.path.exists(long):
        print(f"making a {HOUR_S:g} s capture (once) ...", flush=True)
        run(*ENCSPEED, "simulate", "-o", long, "--voltage", "12", "--duration", f"{HOUR_S}s")
    return ten, None, long


def make_formats():
    """(h)/(i): one capture of 1e7 and one of 1e8 samples per format, made once."""
    made = {}
    for name, seconds, extra in (("mat_1e7.mat", 100, ()), ("mat_1e8.mat", 1000, ()),
                                 ("h5_1e7.h5", 100, ()), ("h5_1e8.h5", 1000, ()),
                                 ("v73_1e7.mat", 100, ("--mat-version", "7.3")),
                                 ("v73_1e8.mat", 1000, ("--mat-version", "7.3")),
                                 ("csv_1e7.csv", 100, ())):
        path = os.path.join(DATA, name)
        if not os.path.exists(path):
            print(f"making {name} (once) ...", flush=True)
            run(*ENCSPEED, "simulate", "-o", path, "--voltage", "12", "--seed", "3",
                "--duration", f"{seconds}s", *extra)
        made[name.rsplit(".", 1)[0]] = path
    return made


def make_sweeps():
    """(e)/(g): 20 captures of 1e6 samples (10 s) and 20 of 1e7 (100 s), made once."""
    folders = {}
    for key, seconds in (("1e6", 10), ("1e7", 100)):
        folder = os.path.join(DATA, f"sweep20_{key}")
        if not os.path.isdir(folder) or len(os.listdir(folder)) < 40:
            print(f"making 20 captures of {key} samples (once) ...", flush=True)
            run(*ENCSPEED, "simulate", "-o", folder, "--voltages", "5:24:1", "--duration",
                f"{seconds}s", "--force")
        folders[key] = folder
    return folders


def moving_path(duration: float = 300.0, repeat: int | None = None) -> dict:
    """(j): the moving captures of ``duration`` s against the steady one, paired runs."""
    made = {}
    for name, speed in (("steady", ("--speed", "20")),
                        ("sine", ("--profile", "sine:20:10:0.2")),
                        ("stopgo", ("--profile", "stopgo:20:2:3"))):
        path = os.path.join(DATA, f"moving_{name}_{int(duration)}s.h5")
        if not os.path.exists(path):
            print(f"making the {duration:g} s {name} capture (once) ...", flush=True)
            run(*ENCSPEED, "simulate", "-o", path, *speed, "--duration", f"{duration}s")
        made[name] = path
    argv = lambda path, *extra: [*ENCSPEED, "estimate", path, "--pul", "160", "--dt", "1ms",  # noqa: E731
                                 "--format", "json", *extra]
    runs = paired({"steady": argv(made["steady"]), "sine": argv(made["sine"]),
                   "stopgo": argv(made["stopgo"]),
                   "sine_ref2s": argv(made["sine"], "--reference-dt", "2s")},
                  repeat or max(3, REPEAT // 2))
    out = {name: spread(r) for name, r in runs.items()}
    for name in ("sine", "stopgo"):
        out[f"{name}_time"] = out[name]["median_s"] / out["steady"]["median_s"]
        out[f"{name}_memory"] = out[name]["peak_rss_mb"] / out["steady"]["peak_rss_mb"]
    out["track"] = out["sine"]["median_s"] / out["sine_ref2s"]["median_s"]
    return out


def paired(commands: dict, repeat: int) -> dict:
    """name -> [(wall s, peak RSS MB)] of each command, the runs interleaved (A B A B ...)."""
    out = {name: [] for name in commands}
    for _ in range(repeat):
        for name, argv in commands.items():
            out[name].append(peak_rss_mb(argv))
    return out


def spread(runs) -> dict:
    """Median, fastest, spread (s) and the largest peak RSS (MB) of paired runs."""
    times = [t for t, _ in runs]
    return {"median_s": statistics.median(times), "min_s": min(times),
            "spread_s": max(times) - min(times), "peak_rss_mb": max(m for _, m in runs)}


def against_minimal(files: dict) -> dict:
    """(h) and (i): encspeed against bench/minimal.py, file by file, interleaved."""
    minimal = [PY, os.path.join(HERE, "minimal.py")]
    out = {}
    for key in ("mat_1e7", "mat_1e8", "h5_1e7", "h5_1e8", "csv_1e7", "v73_1e7", "v73_1e8"):
        path = files[key]
        commands = {"encspeed": [*ENCSPEED, "estimate", path, "--pul", "160", "--dt", "1ms",
                                 "--method", "all", "--format", "json"]}
        if not key.startswith("v73"):
            commands["minimal"] = [*minimal, path]
        runs = paired(commands, REPEAT if not key.startswith("v73") else 2)
        row = {name: spread(r) for name, r in runs.items()}
        if "minimal" in row:
            row["ratio_fastest"] = row["encspeed"]["min_s"] / row["minimal"]["min_s"]
            row["ratio_median"] = row["encspeed"]["median_s"] / row["minimal"]["median_s"]
        out[key] = row
    rows = 1e7
    out["csv_bytes_per_row"] = out["csv_1e7"]["encspeed"]["peak_rss_mb"] * 2**20 / rows
    out["csv_tree_bytes_per_row"] = tree_peak_mb(
        [*ENCSPEED, "estimate", files["csv_1e7"], "--pul", "160", "--dt", "1ms", "--method",
         "all", "--format", "json"]) * 2**20 / rows  # with the second parser's memory
    out["minimal_csv_bytes_per_row"] = out["csv_1e7"]["minimal"]["peak_rss_mb"] * 2**20 / rows
    return out


def sweeps(folders: dict) -> dict:
    """(e): --jobs 1 against --jobs 2 on 20 captures of each size, interleaved; and the
    sweep in this process against the sum of single estimate runs of the same captures."""
    from encspeed_cli.batch import sweep as sw
    from encspeed_cli.analysis.pipeline import Settings, estimate_capture
    from encspeed_cli.io import read_capture

    dts = "1ms,2ms,5ms,10ms,20ms,50ms,100ms"
    out = {}
    for key, folder in folders.items():
        base = [*ENCSPEED, "sweep", folder, "--pul", "160", "--dt", dts, "-k", "1,40",
                "--method", "all"]
        runs = paired({"jobs1": [*base, "--jobs", "1"], "jobs2": [*base, "--jobs", "2"]},
                      REPEAT if key == "1e6" else max(3, REPEAT // 2))  # 1e7: 6-8 s a run
        row = {name: spread(r) for name, r in runs.items()}
        row["speedup_median"] = row["jobs1"]["median_s"] / row["jobs2"]["median_s"]
        row["speedup_fastest"] = row["jobs1"]["min_s"] / row["jobs2"]["min_s"]
        out[key] = row
    settings = Settings(pul=160, dt=1e-3)
    plan = sw.Plan(settings, dts=(1e-3,), ks=(1,))
    collection = sw.collect([folders["1e6"]])
    paths = list(collection.captures)

    def singles():
        for path in paths:
            estimate_capture(read_capture(path), settings, keep=False)

    times = {"sweep": [], "singles": []}
    for _ in range(2 * REPEAT):  # interleaved, 0.4-0.5 s each: the median of 2 x REPEAT
        # pairs, as the machine's noise is as large as what is measured
        for name, fn in (("sweep", lambda: sw.sweep(collection, plan, jobs=1)),
                         ("singles", singles)):
            t = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t)
    out["sum"] = {"sweep_s": statistics.median(times["sweep"]),
                  "singles_s": statistics.median(times["singles"]),
                  "ratio": statistics.median(times["sweep"]) / statistics.median(times["singles"])}
    return out


def dask_against_jobs(folder: str) -> dict:
    """(g): the same sweep with -o on --jobs 2 and on a local Dask cluster, interleaved;
    the rows files compared byte for byte."""
    import filecmp
    import tempfile

    base = [*ENCSPEED, "sweep", folder, "--pul", "160", "--dt", "1ms,10ms,100ms", "-k", "1,40",
            "--method", "all", "--force"]
    with tempfile.TemporaryDirectory() as tmp:
        jobs, dask = os.path.join(tmp, "jobs.csv"), os.path.join(tmp, "dask.csv")
        runs = paired({"jobs2": [*base, "--jobs", "2", "-o", jobs],
                       "dask2": [*base, "--scheduler", "local:2", "-o", dask]},
                      max(2, REPEAT // 2))
        same = filecmp.cmp(jobs, dask, shallow=False)
    row = {name: spread(r) for name, r in runs.items()}
    row["ratio"] = row["dask2"]["median_s"] / row["jobs2"]["median_s"]
    row["same_rows"] = same
    return row


def make_small(count: int = SMALL):
    """``count`` captures of 0.2 s (2e4 samples) in one folder, made once."""
    from encspeed_cli.sim import simulate as sim

    folder = os.path.join(DATA, f"small{count}")
    os.makedirs(folder, exist_ok=True)
    for i in range(count):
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


def small_scaling(few: str, many: str, n_few: int, n_many: int) -> dict:
    """(f): the sweep with -o rows.csv of ``many`` small captures against ``few``,
    interleaved."""
    import tempfile

    def argv(folder, out):
        return [*ENCSPEED, "sweep", folder, "--pul", "160", "--dt", "1ms,10ms", "-k", "1,40",
                "--jobs", "2", "-o", out, "--force"]

    with tempfile.TemporaryDirectory() as tmp:
        times = {"few": [], "many": []}
        for _ in range(2):
            for name, folder in (("few", few), ("many", many)):
                t = time.perf_counter()
                subprocess.run(argv(folder, os.path.join(tmp, f"{name}.csv")),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                times[name].append(time.perf_counter() - t)
    few_s, many_s = statistics.median(times["few"]), statistics.median(times["many"])
    return {"few": n_few, "many": n_many, "few_s": few_s, "many_s": many_s,
            "ratio": many_s / few_s, "captures_ratio": n_many / n_few}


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
    from encspeed_cli.analysis.pipeline import Settings, estimate_capture
    from encspeed_cli.io import read_capture

    ten, _, long = make_data()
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

    starts = paired({"numpy": [PY, "-c", "import numpy"], "help": [*ENCSPEED, "--help"],
                     "estimate": [*ENCSPEED, "estimate", ten, "--pul", "160", "--dt", "1ms",
                                  "--method", "all", "--format", "json"]}, REPEAT)
    t_numpy, t_help, t_est = (spread(starts[k])["median_s"] for k in ("numpy", "help",
                                                                       "estimate"))
    results["c"] = {"import_numpy_s": t_numpy, "help_s": t_help, "estimate_s": t_est,
                    "help_ratio": t_help / t_numpy, "estimate_ratio": t_est / t_numpy}

    wall, rss = peak_rss_mb([*ENCSPEED, "estimate", long, "--pul", "160", "--dt", "1ms",
                             "--method", "all", "--format", "json"])
    _, rss_small = peak_rss_mb([*ENCSPEED, "estimate", ten, "--pul", "160", "--dt", "1ms",
                                "--method", "all", "--format", "json"])
    long_n = int(HOUR_S * 100_000)
    results["d"] = {"duration_s": HOUR_S, "samples": long_n, "wall_s": wall, "peak_rss_mb": rss,
                    "msamples_per_s": long_n / wall / 1e6, "peak_rss_10s_capture_mb": rss_small}

    results["e"] = sweeps(make_sweeps())
    results["f"] = output_cost(make_small())
    results["f"]["scaling"] = small_scaling(make_small(), make_small(10 * SMALL), SMALL,
                                            10 * SMALL)
    results["g"] = dask_against_jobs(make_sweeps()["1e7"])
    hi = against_minimal(make_formats())
    results["h"] = hi
    results["j"] = moving_path()
    results["j_hour"] = moving_path(HOUR_S, 1)
    results["machine"]["load_1min_after"] = os.getloadavg()[0]
    measured = {"a": results["a"]["ratio"], "b": results["b"]["speedup"],
                "c": results["c"]["help_ratio"], "d": results["d"]["peak_rss_mb"],
                "e1e6": results["e"]["1e6"]["speedup_median"],
                "e1e7": results["e"]["1e7"]["speedup_median"],
                "e_sum": results["e"]["sum"]["ratio"],
                "f": results["f"]["worst"], "f_scale": results["f"]["scaling"]["ratio"],
                "g": results["g"]["ratio"] if results["g"]["same_rows"] else float("inf"),
                **{f"h_{k}": hi[k]["ratio_fastest"] for k in ("mat_1e7", "mat_1e8", "h5_1e7",
                                                              "h5_1e8", "csv_1e7")},
                "i_flat": results["d"]["peak_rss_mb"] / hi["h5_1e8"]["encspeed"]["peak_rss_mb"],
                "i_csv": max(hi["csv_bytes_per_row"], hi["csv_tree_bytes_per_row"]),
                "j_sine_t": results["j"]["sine_time"], "j_stopgo_t": results["j"]["stopgo_time"],
                "j_sine_m": results["j"]["sine_memory"],
                "j_stopgo_m": results["j"]["stopgo_memory"], "j_track": results["j"]["track"],
                **{f"{key}_hour": results["j_hour"][name] for key, name in (
                    ("j_sine_t", "sine_time"), ("j_stopgo_t", "stopgo_time"),
                    ("j_sine_m", "sine_memory"), ("j_stopgo_m", "stopgo_memory"),
                    ("j_track", "track"))}}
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
    a, b, c, d, e, f, g, h = (r[k] for k in "abcdefgh")
    rows = [
        ("(a) pipeline / floor, 10 s capture, --method all", f"{a['ratio']:.2f}x",
         f"{a['pipeline_s'] * 1e3:.0f} ms vs {a['floor_s'] * 1e3:.0f} ms, "
         f"{a['pipeline_msamples_per_s']:.0f} MS/s", [t["a"]]),
        ("(b) per-sample Simulink-style port / pipeline", f"{b['speedup']:.0f}x",
         f"{b['simulink_port_s']:.2f} s vs {b['pipeline_s'] * 1e3:.0f} ms; a minimal "
         f"loop (no blocks) takes {b['loop_s']:.2f} s, {b['speedup_vs_minimal_loop']:.0f}x "
         f"the pipeline and {b['floor_vs_minimal_loop']:.1f}x the floor", [t["b"]]),
        ("(c) encspeed --help / import numpy", f"{c['help_ratio']:.2f}x",
         f"{c['help_s'] * 1e3:.0f} ms vs {c['import_numpy_s'] * 1e3:.0f} ms; "
         f"estimate --method all {c['estimate_s'] * 1e3:.0f} ms "
         f"({c['estimate_ratio']:.1f}x)", [t["c"]]),
        (f"(d) peak RSS, {d['duration_s']:g} s capture (.h5)", f"{d['peak_rss_mb']:.0f} MB",
         f"{d['wall_s']:.0f} s, {d['msamples_per_s']:.0f} MS/s; 10 s capture "
         f"{d['peak_rss_10s_capture_mb']:.0f} MB", [t["d"]]),
    ]
    for key, target in (("1e6", "e1e6"), ("1e7", "e1e7")):
        x = e[key]
        rows.append((f"(e) sweep of 20 captures of {key} samples, jobs 1 / jobs 2",
                     f"{x['speedup_median']:.2f}x",
                     f"medians {x['jobs1']['median_s']:.2f} s vs {x['jobs2']['median_s']:.2f} s "
                     f"(spread {x['jobs1']['spread_s']:.2f} / {x['jobs2']['spread_s']:.2f} s), "
                     f"fastest {x['speedup_fastest']:.2f}x", [t[target]]))
    rows.append(("(e) sweep --jobs 1 in process / sum of single estimates (20 x 1e6)",
                 f"{e['sum']['ratio']:.2f}x",
                 f"{e['sum']['sweep_s']:.2f} s vs {e['sum']['singles_s']:.2f} s", [t["e_sum"]]))
    rows.append((f"(f) sweep of {f['captures']} small captures, with -o / without",
                 f"{f['worst']:.2f}x", ", ".join(f"{k} {v:.2f}x" for k, v in f["ratios"].items())
                 + f"; {f['none_s']:.2f} s without", [t["f"]]))
    sc = f["scaling"]
    rows.append((f"(f) {sc['many']} small captures / {sc['few']}, -o rows.csv",
                 f"{sc['ratio']:.2f}x", f"{sc['many_s']:.1f} s vs {sc['few_s']:.2f} s "
                 f"({sc['captures_ratio']:.0f}x the captures)", [t["f_scale"]]))
    rows.append(("(g) 20 x 1e7 on a local Dask cluster / --jobs 2", f"{g['ratio']:.2f}x",
                 f"{g['dask2']['median_s']:.2f} s vs {g['jobs2']['median_s']:.2f} s, the "
                 f"cluster's start included; rows {'identical' if g['same_rows'] else 'DIFFER'}",
                 [t["g"]]))
    for key in ("mat_1e7", "mat_1e8", "h5_1e7", "h5_1e8", "csv_1e7"):
        x, target = h[key], f"h_{key}"
        rows.append((f"(h) estimate / minimal script, {key.replace('_', ' ')}",
                     f"{x['ratio_fastest']:.2f}x",
                     f"fastest {x['encspeed']['min_s']:.2f} s vs {x['minimal']['min_s']:.2f} s, "
                     f"medians {x['ratio_median']:.2f}x; peak "
                     f"{x['encspeed']['peak_rss_mb']:.0f} MB vs "
                     f"{x['minimal']['peak_rss_mb']:.0f} MB", [t[target]]))
    rows.append(("(i) peak RSS, 3600 s / 1000 s capture (.h5)", f"{t['i_flat']['measured']:.2f}x",
                 f"{d['peak_rss_mb']:.0f} MB vs {h['h5_1e8']['encspeed']['peak_rss_mb']:.0f} MB; "
                 f"v7.3 1e7 / 1e8: {h['v73_1e7']['encspeed']['peak_rss_mb']:.0f} / "
                 f"{h['v73_1e8']['encspeed']['peak_rss_mb']:.0f} MB", [t["i_flat"]]))
    rows.append(("(i) peak RSS per row, CSV of 1e7 rows", f"{h['csv_bytes_per_row']:.0f} B",
                 f"with the second parser process {h['csv_tree_bytes_per_row']:.0f} B; the "
                 f"pandas script {h['minimal_csv_bytes_per_row']:.0f} B", [t["i_csv"]]))
    for j, length, end in ((r["j"], "300 s", ""), (r["j_hour"], f"{HOUR_S:g} s", "_hour")):
        for name in ("sine", "stopgo"):
            rows.append((f"(j) {name} / steady, {length} at 100 kS/s: time, peak memory",
                         f"{j[f'{name}_time']:.2f}x, {j[f'{name}_memory']:.2f}x",
                         f"{j[name]['median_s']:.2f} s vs {j['steady']['median_s']:.2f} s, "
                         f"{j[name]['peak_rss_mb']:.0f} MB vs {j['steady']['peak_rss_mb']:.0f} MB",
                         [t[f"j_{name}_t{end}"], t[f"j_{name}_m{end}"]]))
        rows.append((f"(j) sine / the same with --reference-dt 2s (no track), {length}",
                     f"{j['track']:.2f}x",
                     f"{j['sine']['median_s']:.2f} s vs {j['sine_ref2s']['median_s']:.2f} s",
                     [t[f"j_track{end}"]]))
    m = r["machine"]
    lines = [f"machine: {m['cpu']}, {m['cores']} cores, load {m.get('load_1min', 0):.2f} before "
             f"and {m.get('load_1min_after', 0):.2f} after, Python {m['python']}, "
             f"numpy {m['numpy']}",
             "", "| measurement | result | detail | target |", "|---|---|---|---|"]
    for name, value, detail, targets in rows:
        verdict = "; ".join(f"{x['target']} {'met' if x['met'] else 'MISSED'}" for x in targets)
        lines.append(f"| {name} | {value} | {detail} | {verdict} |")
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
