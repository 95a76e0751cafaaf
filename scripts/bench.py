#!/usr/bin/env python3
"""Every comparison the README's Performance table quotes, from one command.

    .venv/bin/python scripts/bench.py --quick       # the README's numbers (about 5 minutes on 2 cores)
    .venv/bin/python scripts/bench.py --full        # more repeats
    .venv/bin/python scripts/bench.py --quick --tuned --only pipeline,demo

It builds what it measures (release; `--tuned` adds RUSTFLAGS="-C target-cpu=x86-64-v3" in
its own target directory, target/tuned, so the portable build stays as it is), runs each
comparison with its anchor side by side, interleaved over repeated rounds so that the shared
host's drift hits both alike, and writes

* docs/benchmarks.json: the machine, the commit, the build and every sample;
* docs/benchmarks.md: min / median / max of every measurement, the ratios and the commands;
* the README's Performance table, between `<!-- bench:start -->` and `<!-- bench:end -->`,
  copied from the headline table of docs/benchmarks.md.

A comparison that fails is written down as failed with the end of its error output; the others
still run. The inputs are the scans in ../shared/meshes (relative to the repository root).
Everything a run writes (outputs, caches) goes to a temporary directory.

Set-up, once, from the repository root:
    python3 -m venv .venv && .venv/bin/pip install -r scripts/requirements.txt
"""

import argparse
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = ROOT / "scripts"
MESHES = ROOT.parent / "shared" / "meshes"
VENV = ROOT / ".venv"
SETUP = "python3 -m venv .venv && .venv/bin/pip install -r scripts/requirements.txt"
DOC = ROOT / "docs" / "benchmarks.md"
RAW = ROOT / "docs" / "benchmarks.json"
README = ROOT / "README.md"
MARK_START, MARK_END = "<!-- bench:start -->", "<!-- bench:end -->"
TUNED_RUSTFLAGS = "-C target-cpu=x86-64-v3"
IGEA_1M = MESHES / "igea-loop-1m.ply"
NEEDED_MESHES = ["igea-loop-1m.ply", "igea.ply", "bumpy.obj"]

# Repeats per mode. Every timing is a set of samples from alternated rounds; a pipeline round
# is four runs of the 1M scan; a stylization round converges bumpy on one thread and on two,
# and every fifth round igea too (converging it takes a minute of CPU).
MODES = {
    "quick": {"decimation": 5, "stylize": 5, "upsample": 5, "io": 3, "pipeline": 8, "scaling": 1, "batch": 3, "demo": 10},
    "full": {"decimation": 11, "stylize": 15, "upsample": 11, "io": 11, "pipeline": 11, "scaling": 3, "batch": 7, "demo": 21},
}
COMPARISONS = ["decimation", "stylize", "upsample", "io", "pipeline", "scaling", "batch", "demo"]


def ensure_venv(argv):
    """Re-runs this script under the repository's venv, or says how to make it."""
    here = Path(sys.prefix).resolve()
    if here != VENV.resolve():
        python = VENV / "bin" / "python"
        if not python.exists():
            sys.exit(f"bench.py needs the scripts' venv, which is missing. From {ROOT}:\n    {SETUP}")
        os.execv(str(python), [str(python), str(Path(__file__).resolve()), *argv])
    try:
        import fast_simplification  # noqa: F401
        import numpy  # noqa: F401
        import pymeshlab  # noqa: F401
    except ImportError as e:
        sys.exit(f"the venv {VENV} lacks a package ({e}). From {ROOT}:\n    .venv/bin/pip install -r scripts/requirements.txt")


class Failed(Exception):
    """A sub-benchmark that could not run; the message ends with the tail of its stderr."""


def tail(text, lines=15):
    return "\n".join((text or "").strip().splitlines()[-lines:])


def run(cmd, env=None, cwd=ROOT):
    """Runs `cmd`, returning the completed process; raises Failed with its stderr tail."""
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env, cwd=cwd)
    if proc.returncode != 0:
        raise Failed(f"`{shell(cmd)}` exited with {proc.returncode}:\n{tail(proc.stderr or proc.stdout)}")
    return proc


def shell(cmd):
    """`cmd` as one would type it from the repository root."""
    out = []
    for c in cmd:
        c = str(c)
        if c.startswith(str(ROOT) + "/"):
            c = c[len(str(ROOT)) + 1 :]
        elif c.startswith(str(MESHES)):
            c = "../shared/meshes" + c[len(str(MESHES)) :]
        out.append(c if re.fullmatch(r"[\w./=:,+-]+", c) else "'" + c + "'")
    return " ".join(out)


def stats(samples):
    """min / median / max of `samples` with the samples themselves."""
    return {
        "min": min(samples),
        "median": statistics.median(samples),
        "max": max(samples),
        "samples": samples,
    }


# ---------------------------------------------------------------------------------------------
# The machine and the build


def machine():
    info = {"cpu": None, "cores": os.cpu_count(), "memory_gib": None, "kernel": platform.release()}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                info["memory_gib"] = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    return info


def git_state():
    def out(*args):
        proc = subprocess.run(["git", *args], capture_output=True, text=True, cwd=ROOT)
        return proc.stdout.strip() if proc.returncode == 0 else None

    # The files this script writes do not make the tree dirty: they are its output.
    own = {"docs/benchmarks.md", "docs/benchmarks.json", "README.md"}
    status = out("status", "--porcelain") or ""
    changed = [line[3:] for line in status.splitlines() if line[3:] not in own]
    return {"commit": out("rev-parse", "HEAD"), "dirty": bool(changed), "dirty_files": changed[:20]}


def rustc_version():
    proc = subprocess.run(["rustc", "-V"], capture_output=True, text=True, cwd=ROOT)
    # The release's commit names the toolchain; its build date is not part of the machine.
    return re.sub(r" \d{4}-\d{2}-\d{2}\)", ")", proc.stdout.strip()) or None


class Build:
    """The release artifacts, built with the portable or the tuned flags."""

    def __init__(self, tuned):
        self.tuned = tuned
        self.env = dict(os.environ)
        for var in ("RUSTFLAGS", "CARGO_ENCODED_RUSTFLAGS"):
            self.env.pop(var, None)
        if tuned:
            self.env["RUSTFLAGS"] = TUNED_RUSTFLAGS
            self.env["CARGO_TARGET_DIR"] = str(ROOT / "target" / "tuned")
        self.target = Path(self.env.get("CARGO_TARGET_DIR", ROOT / "target"))
        self.artifacts = {}
        self.errors = {}
        self.command = None

    def describe(self):
        return {
            "flavour": "tuned" if self.tuned else "portable",
            "rustflags": TUNED_RUSTFLAGS if self.tuned else "",
            "target_dir": shell([self.target]),
        }

    # What each artifact is: (package, target kind, target name).
    TARGETS = {
        "cubist": ("cubist", "bin", "cubist"),
        "decimate_file": ("cubist-decimate", "example", "decimate_file"),
        "stylize_bench": ("cubist-stylize", "bench", "stylize"),
        "upsample_bench": ("cubist-upsample", "bench", "upsample"),
        "io_bench": ("cubist-io", "bench", "io"),
        "bench_batch": ("cubist", "example", "bench_batch"),
    }

    def plan(self, names):
        """One cargo invocation for every artifact in `names`: the release profile throughout,
        and one feature resolution, so that no dependency is built twice."""
        cmd = ["cargo", "build", "--release", "--locked"]
        for name in names:
            package, kind, target = self.TARGETS[name]
            cmd += ["-p", package, f"--{kind}", target]
        return cmd

    def prefix(self):
        return f'RUSTFLAGS="{TUNED_RUSTFLAGS}" CARGO_TARGET_DIR=target/tuned ' if self.tuned else ""

    def build(self, names):
        if not names:
            return
        cmd = self.plan(names)
        self.command = self.prefix() + shell(cmd)
        print(f"bench: building: {self.command}", file=sys.stderr, flush=True)
        proc = subprocess.run(cmd + ["--message-format=json"], capture_output=True, text=True, env=self.env, cwd=ROOT)
        if proc.returncode != 0:
            self.errors = {name: f"`{self.command}` failed:\n{tail(proc.stderr)}" for name in names}
            return
        for line in proc.stdout.splitlines():
            try:
                msg = json.loads(line)
            except json.JSONDecodeError:
                continue
            if msg.get("reason") != "compiler-artifact" or not msg.get("executable"):
                continue
            target = msg.get("target", {})
            for name, (_, kind, target_name) in self.TARGETS.items():
                if target.get("name") == target_name and kind in target.get("kind", []):
                    self.artifacts[name] = Path(msg["executable"])
        for name in names:
            if name not in self.artifacts:
                self.errors[name] = f"`{self.command}` named no executable for {name}"

    def get(self, name):
        if name in self.errors:
            raise Failed(self.errors[name])
        if name not in self.artifacts:
            raise Failed(f"{name} was not built")
        return self.artifacts[name]


# ---------------------------------------------------------------------------------------------
# The comparisons. Each returns a dict: "tables" (title, header, rows of cells), "headline"
# (rows for the README), "commands" and "raw" (every sample).


def bench_cmd(name):
    return f".venv/bin/python scripts/bench.py --quick --only {name}"


def fmt_s(x):
    return f"{x:.3f} s" if x < 10 else f"{x:.1f} s"


def fmt_ms(x):
    return f"{x:.1f} ms" if x < 100 else f"{x:.0f} ms"


def row3(label, st, fmt, n=True):
    """A table row: label, min, median, max (and the sample count)."""
    cells = [label, fmt(st["min"]), fmt(st["median"]), fmt(st["max"])]
    return cells + [str(len(st["samples"]))] if n else cells


def ratio_cell(st, unit="x"):
    return f"{st['median']:.2f}{unit} ({st['min']:.2f}-{st['max']:.2f})"


def faster(r, digits=1):
    """A speed ratio (anchor time / cubist time) in words."""
    return f"{r:.{digits}f}x faster" if r >= 1 else f"{1 / r:.{digits}f}x slower"


STATS_HEADER = ["", "min", "median", "max", "n"]


def decimation(build, rounds, work, full):
    sys.path.insert(0, str(SCRIPTS))
    import compare_decimation as cd

    exe = build.get("decimate_file")
    targets = [5000, 20000]
    cases = {}
    for faces in targets:
        mesh_path, n_faces, faces, src, arrays = cd.prepare(f"{IGEA_1M}:{faces}", work)
        cases[faces] = {"n_faces": n_faces, "src": src, "arrays": arrays}
    samples = {(f, who): [] for f in targets for who in ("cubist-1", "cubist-2", "fs")}
    cpu = {(f, who): [] for f in targets for who in ("cubist-1", "cubist-2", "fs")}

    def threads(n):
        env = dict(os.environ)
        env["RAYON_NUM_THREADS"] = str(n)
        return env

    for r in range(rounds):
        for faces in targets:
            c = cases[faces]
            order = ["cubist-1", "fs", "cubist-2"]
            for who in order if r % 2 == 0 else order[::-1]:
                if who == "fs":
                    calls, c_cpu = cd.fs_calls(c["arrays"], faces, work / f"fs-{faces}.npz", 1)
                else:
                    n = int(who[-1])
                    out = work / f"cubist-{faces}.ply"
                    calls, c_cpu = cd.cubist_calls(exe, c["src"], out, faces, 1, env=threads(n))
                samples[faces, who].append(calls[0])
                cpu[faces, who].append(c_cpu)
    # Quality once per case: cubist's output is the same at any thread count. A measurement
    # samples as many points as the input has faces (fewer moved the maximum by 15 %), about
    # 16 s of CPU each, so --quick measures the headline pair only, two at a time.
    methods = ("cubist", "fast-simplification", "pymeshlab")
    jobs = [(f, who) for f in targets for who in methods] if full else [(5000, "cubist"), (5000, "pymeshlab")]
    outputs, pm_time = {}, {}
    for faces in targets:
        outputs[faces, "cubist"] = work / f"cubist-{faces}.ply"
        outputs[faces, "fast-simplification"] = work / f"fs-{faces}.ply"
        cd.save_fs_result(work / f"fs-{faces}.npz", outputs[faces, "fast-simplification"])
        if (faces, "pymeshlab") in jobs:
            outputs[faces, "pymeshlab"] = work / f"pymeshlab-{faces}.ply"
            pm_time[faces] = cd.pymeshlab_run(cases[faces]["src"], faces, outputs[faces, "pymeshlab"])

    def measure(job):
        # Each measurement is a process of its own (meshmetrics.py), so two threads run two.
        c, path = cases[job[0]], outputs[job]
        (fm, fx), (cm, cx) = cd.hausdorff(c["src"], path, max(c["n_faces"], 100_000))
        return {"full_to_coarse": [fm, fx], "coarse_to_full": [cm, cx]}

    with ThreadPoolExecutor(2) as pool:
        quality = dict(zip(jobs, pool.map(measure, jobs)))
    for job, q in quality.items():
        loaded = cd.load(outputs[job])
        q["faces"] = loaded.current_mesh().face_number()

    raw = {"input_faces": cases[targets[0]]["n_faces"], "cases": {}}
    timing_rows, ratio_rows, quality_rows, headline = [], [], [], []
    for faces in targets:
        st = {who: stats(samples[faces, who]) for who in ("cubist-1", "cubist-2", "fs")}
        ratios = {
            n: stats([a / b for a, b in zip(samples[faces, f"cubist-{n}"], samples[faces, "fs"])]) for n in (1, 2)
        }
        raw["cases"][str(faces)] = {
            "seconds": {k: v for k, v in st.items()},
            "cpu_seconds_first_call": {k: cpu[faces, k] for k in st},
            "ratio_to_fast_simplification": {f"cubist-{n}": ratios[n] for n in (1, 2)},
            "pymeshlab_seconds": {"wall": pm_time[faces][0], "cpu": pm_time[faces][1]} if faces in pm_time else None,
            "quality": {who: quality[faces, who] for who in methods if (faces, who) in quality},
        }
        timing_rows += [
            row3(f"{faces:,} faces: cubist, one thread", st["cubist-1"], fmt_s),
            row3(f"{faces:,} faces: cubist, two threads", st["cubist-2"], fmt_s),
            row3(f"{faces:,} faces: fast-simplification", st["fs"], fmt_s),
        ]
        ratio_rows += [
            [f"{faces:,} faces: cubist one thread / fast-simplification", ratio_cell(ratios[1])],
            [f"{faces:,} faces: cubist two threads / fast-simplification", ratio_cell(ratios[2])],
        ]
        for who in methods:
            if (faces, who) not in quality:
                continue
            q = quality[faces, who]
            quality_rows.append(
                [f"{faces:,}", who, f"{q['faces']:,}"]
                + [f"{q['full_to_coarse'][0]:.4f} / {q['full_to_coarse'][1]:.3f}"]
                + [f"{q['coarse_to_full'][0]:.4f} / {q['coarse_to_full'][1]:.3f}"]
            )
        for n in (1, 2) if faces == 5000 else (1,):
            headline.append(
                [
                    f"decimate `igea-loop-1m.ply` ({raw['input_faces'] / 1e6:.2f}M faces) to {faces:,} faces, "
                    f"{'one thread' if n == 1 else 'two threads'}, cold call, history recorded",
                    f"{st[f'cubist-{n}']['median']:.3f} s",
                    f"fast-simplification: {st['fs']['median']:.3f} s",
                    f"{ratios[n]['median']:.2f}x the time",
                    f"`{bench_cmd('decimation')}`",
                ]
            )
    q, p = quality[5000, "cubist"], quality[5000, "pymeshlab"]
    headline.append(
        [
            "decimation quality, 5,000 faces: Hausdorff mean / max from the input to the result, % of the diagonal",
            f"{q['full_to_coarse'][0]:.4f} / {q['full_to_coarse'][1]:.3f}",
            f"pymeshlab: {p['full_to_coarse'][0]:.4f} / {p['full_to_coarse'][1]:.3f}",
            f"{q['full_to_coarse'][0] / p['full_to_coarse'][0]:.2f} / {q['full_to_coarse'][1] / p['full_to_coarse'][1]:.2f}",
            f"`{bench_cmd('decimation')}`",
        ]
    )
    commands = [
        f"`RAYON_NUM_THREADS=1 {shell([exe, IGEA_1M, 'OUT.ply', '--faces', 5000, '--repeat', 1])}`"
        " (times the decimation call alone, history included; prints one JSON line)",
        "fast-simplification 0.2.0 `simplify(points, tris, target_count=N)` in a fresh Python process"
        " (`scripts/compare_decimation.py --fs-worker`)",
        "quality: `scripts/meshmetrics.py` (pymeshlab `get_hausdorff_distance`, as many samples as input faces)",
    ]
    return {
        "lead": f"`igea-loop-1m.ply` ({raw['input_faces']:,} faces, unreferenced vertices removed) decimated by each "
        "method, the first call in a fresh process (what one command-line run costs). Each round runs cubist on "
        "one thread, fast-simplification, and cubist on two threads, in alternating order; the ratio is "
        "taken within each round.",
        "tables": [
            ("Decimation time, seconds", STATS_HEADER, timing_rows),
            ("Time ratio, median of the rounds (min-max)", ["", "ratio"], ratio_rows),
            (
                "Quality: Hausdorff distance, % of the input's diagonal, mean / max",
                ["target", "method", "faces", "full to coarse", "coarse to full"],
                quality_rows,
            ),
        ],
        "headline": headline,
        "commands": commands,
        "raw": raw,
    }


STYLIZE_RUN = re.compile(
    r"^(?P<name>\S+) \((?P<threads>\d+) threads?\): (?P<vertices>\d+) vertices, precompute (?P<pre>[\d.]+) ms, "
    r"(?P<iterations>\d+) iterations"
)
STYLIZE_ITER = re.compile(r"^\s+per iteration: (?P<ms>[\d.]+) ms")
STYLIZE_REF = re.compile(r"^\s+reference: (?P<iterations>\d+) iterations")
STYLIZE_REF_MS = re.compile(r"([\d.]+) ms per iteration")
STYLIZE_REF_PRE = re.compile(r"precompute ([\d.]+) s")


def parse_stylize(text):
    """The stylize bench's lines, per (mesh, threads): precompute s, ms per iteration,
    iterations, and the reference's constants where it prints them."""
    runs, current = {}, None
    for line in text.splitlines():
        if m := STYLIZE_RUN.match(line):
            current = (m["name"], int(m["threads"]))
            runs[current] = {
                "vertices": int(m["vertices"]),
                "precompute_s": float(m["pre"]) / 1e3,
                "iterations": int(m["iterations"]),
            }
        elif current and (m := STYLIZE_ITER.match(line)):
            runs[current]["ms_per_iteration"] = float(m["ms"])
        elif current and STYLIZE_REF.match(line):
            ref = {"iterations": int(STYLIZE_REF.match(line)["iterations"])}
            if m := STYLIZE_REF_MS.search(line):
                ref["ms_per_iteration"] = float(m[1])
            if m := STYLIZE_REF_PRE.search(line):
                ref["precompute_s"] = float(m[1])
            runs[current]["reference"] = ref
    return runs


def stylize(build, rounds, work, full):
    exe = build.get("stylize_bench")
    meshes = ["bumpy.obj", "igea.ply"]
    samples = {}
    reference = {}
    vertices = {}
    for r in range(rounds):
        these = [m for m in meshes if m == "bumpy.obj" or r % 5 == 0]
        out = run([exe, *(MESHES / m for m in these)]).stdout
        runs = parse_stylize(out)
        for mesh in these:
            for threads in (1, 2):
                got = runs.get((mesh, threads))
                if not got or "ms_per_iteration" not in got:
                    raise Failed(f"the stylize bench printed no figures for {mesh} on {threads} thread(s):\n{tail(out)}")
                vertices[mesh] = got["vertices"]
                reference[mesh] = got.get("reference", {})
                for key in ("precompute_s", "ms_per_iteration", "iterations"):
                    samples.setdefault((mesh, threads, key), []).append(got[key])
    rows, ratio_rows, headline, raw = [], [], [], {"reference": reference, "vertices": vertices, "runs": {}}
    for mesh in meshes:
        for threads in (1, 2):
            label = f"{mesh} ({vertices[mesh]:,} vertices), {'one thread' if threads == 1 else 'two threads'}"
            per_it = stats(samples[mesh, threads, "ms_per_iteration"])
            pre = stats(samples[mesh, threads, "precompute_s"])
            its = samples[mesh, threads, "iterations"]
            raw["runs"][f"{mesh}/{threads}"] = {"ms_per_iteration": per_it, "precompute_s": pre, "iterations": its}
            rows.append(row3(f"{label}: per outer iteration", per_it, fmt_ms))
            rows.append(row3(f"{label}: precomputation", pre, fmt_s))
            ref = reference[mesh]
            if "ms_per_iteration" in ref:
                r = stats([ref["ms_per_iteration"] / x for x in per_it["samples"]])
                ratio_rows.append([f"{label}: per iteration", f"{ref['ms_per_iteration']} ms", ratio_cell(r, "x the speed")])
                raw["runs"][f"{mesh}/{threads}"]["speedup_per_iteration"] = r
                if threads == 1 or mesh == "bumpy.obj":
                    headline.append(
                        [
                            f"stylize `{mesh}` ({vertices[mesh] / 1e3:.0f}k vertices), per outer iteration, "
                            f"{'one thread' if threads == 1 else 'two threads'}",
                            fmt_ms(per_it["median"]),
                            f"the authors' program, one core: {ref['ms_per_iteration']} ms (quoted, not re-run)",
                            faster(r["median"]),
                            f"`{bench_cmd('stylize')}`",
                        ]
                    )
            if "precompute_s" in ref:
                r = stats([ref["precompute_s"] / x for x in pre["samples"]])
                ratio_rows.append([f"{label}: precomputation", f"{ref['precompute_s']} s", ratio_cell(r, "x the speed")])
                raw["runs"][f"{mesh}/{threads}"]["speedup_precompute"] = r
                if threads == 1:
                    headline.append(
                        [
                            f"stylize `{mesh}` ({vertices[mesh] / 1e3:.0f}k vertices), precomputation, one thread",
                            fmt_s(pre["median"]),
                            f"the authors' program: {ref['precompute_s']} s (quoted)",
                            faster(r["median"]),
                            f"`{bench_cmd('stylize')}`",
                        ]
                    )
        one = samples[mesh, 1, "ms_per_iteration"]
        two = samples[mesh, 2, "ms_per_iteration"]
        r = stats([a / b for a, b in zip(one, two)])
        ratio_rows.append([f"{mesh}: two threads against one, per iteration", "one thread", ratio_cell(r, "x the speed")])
        raw["runs"][f"{mesh}/two_threads_speedup"] = r
        if mesh == "igea.ply":
            headline.append(
                [
                    f"stylize `{mesh}` ({vertices[mesh] / 1e3:.0f}k vertices), per outer iteration, two threads",
                    fmt_ms(stats(two)["median"]),
                    f"one thread, same run: {fmt_ms(stats(one)['median'])}",
                    faster(r["median"], 2),
                    f"`{bench_cmd('stylize')}`",
                ]
            )
    return {
        "lead": "Cubic stylization to convergence at the default settings, on one thread and on two (igea in every "
        "fifth round only), beside the "
        "authors' program rebuilt from their code and run serially (g++ -O3 -march=native); its figures are "
        "constants quoted in the stylize bench, since that program is not part of the project.",
        "tables": [
            ("Stylization", STATS_HEADER, rows),
            ("Against the authors' program (median of the samples, min-max)", ["", "reference", "ratio"], ratio_rows),
        ],
        "headline": headline,
        "commands": [f"`{build.prefix()}cargo bench -p cubist-stylize --bench stylize -- {' '.join('../shared/meshes/' + m for m in meshes)}`"],
        "raw": raw,
    }


UPSAMPLE_ANCHOR = re.compile(r"^anchors: history decode min (?P<decode>[\d.]+) s")
UPSAMPLE_KEPT = re.compile(
    r"^Kept: wall min (?P<min>[\d.]+) s, median (?P<median>[\d.]+) s; cpu min (?P<cpu>[\d.]+) s.*peak RSS (?P<rss>[\d.]+) MB"
)
UPSAMPLE_HEAD = re.compile(r"^\S+: (?P<coarse>\d+) -> (?P<full>\d+) faces")


def upsample(build, rounds, work, full):
    exe = build.get("upsample_bench")
    env = dict(os.environ)
    env["CUBIST_BENCH_KEPT_ONLY"] = "1"
    wall, decode, rss, cpu = [], [], [], []
    faces = None
    for _ in range(rounds):
        out = run([exe], env=env).stdout
        a = k = None
        for line in out.splitlines():
            a = UPSAMPLE_ANCHOR.match(line) or a
            k = UPSAMPLE_KEPT.match(line) or k
            if m := UPSAMPLE_HEAD.match(line):
                faces = (int(m["coarse"]), int(m["full"]))
        if not (a and k):
            raise Failed(f"the upsample bench printed no timing:\n{tail(out)}")
        wall.append(float(k["min"]))
        cpu.append(float(k["cpu"]))
        rss.append(float(k["rss"]))
        decode.append(float(a["decode"]))
    ratio = stats([w / d for w, d in zip(wall, decode)])
    st, dst = stats(wall), stats(decode)
    what = f"{faces[0] / 1e3:.0f}k -> {faces[1] / 1e6:.2f}M faces" if faces else "5k -> 1.07M faces"
    return {
        "lead": f"Upsampling igea-loop-1m.ply {what} (the default transform update), beside decoding the serialised "
        "history, the least any upsampler must read. Each sample is the fastest of the bench's five runs in one "
        "process; the ratio is taken within each process.",
        "tables": [
            (
                "Upsampling",
                STATS_HEADER,
                [
                    row3("upsample", st, fmt_s),
                    row3("decode the history (anchor)", dst, fmt_s),
                    row3("upsample CPU", stats(cpu), fmt_s),
                    row3("peak RSS of the bench process, MB", stats(rss), lambda x: f"{x:.0f}"),
                ],
            ),
            ("Ratio, median (min-max)", ["", "ratio"], [["upsample / history decode", ratio_cell(ratio)]]),
        ],
        "headline": [
            [
                f"upsample {what}",
                fmt_s(st["median"]),
                f"decoding the history: {fmt_s(dst['median'])}",
                f"{ratio['median']:.1f}x the time",
                f"`{bench_cmd('upsample')}`",
            ]
        ],
        "commands": [f"`{build.prefix()}CUBIST_BENCH_KEPT_ONLY=1 cargo bench -p cubist-upsample --bench upsample`"],
        "raw": {"faces": faces, "upsample_s": st, "decode_s": dst, "cpu_s": stats(cpu), "peak_rss_mb": stats(rss), "ratio": ratio},
    }


IO_LINE = re.compile(r"^(?P<label>.+?)\s+min\s+(?P<min>[\d.]+) ms\s+median\s+(?P<median>[\d.]+) ms")
IO_STEPS = {"plain": "plain fs::read (ply)", "read": "read_mesh (binary ply)", "write": "write binary ply"}


def io(build, rounds, work, full):
    exe = build.get("io_bench")
    env = dict(os.environ)
    env["CUBIST_BENCH_REPEATS"] = "1"
    samples = {k: [] for k in IO_STEPS}
    for _ in range(rounds):
        out = run([exe], env=env).stdout
        got = {m["label"]: float(m["min"]) / 1e3 for m in map(IO_LINE.match, out.splitlines()) if m}
        for key, label in IO_STEPS.items():
            if label not in got:
                raise Failed(f"the io bench printed no line `{label}`:\n{tail(out)}")
            samples[key].append(got[label])
    st = {k: stats(v) for k, v in samples.items()}
    read_r = stats([a / b for a, b in zip(samples["read"], samples["plain"])])
    write_r = stats([a / b for a, b in zip(samples["write"], samples["plain"])])
    cmd = f"`{bench_cmd('io')}`"
    return {
        "lead": "Reading and writing igea-loop-1m.ply (binary PLY) with cubist-io, beside a plain `fs::read` of the "
        "same file (page cache warm). Each sample is one call; each process measures all three once.",
        "tables": [
            (
                "Binary PLY, 1M faces",
                STATS_HEADER,
                [
                    row3("read_mesh", st["read"], fmt_s),
                    row3("write_mesh", st["write"], fmt_s),
                    row3("plain fs::read (anchor)", st["plain"], fmt_s),
                ],
            ),
            (
                "Ratio, median (min-max)",
                ["", "ratio"],
                [["read_mesh / fs::read", ratio_cell(read_r)], ["write_mesh / fs::read", ratio_cell(write_r)]],
            ),
        ],
        "headline": [
            [
                "read `igea-loop-1m.ply` (binary PLY, 1.07M faces)",
                fmt_s(st["read"]["median"]),
                f"plain `fs::read` of the file: {fmt_s(st['plain']['median'])}",
                f"{read_r['median']:.1f}x the time",
                cmd,
            ],
            [
                "write the same mesh as binary PLY",
                fmt_s(st["write"]["median"]),
                f"plain `fs::read` of the file: {fmt_s(st['plain']['median'])}",
                f"{write_r['median']:.1f}x the time",
                cmd,
            ],
        ],
        "commands": [f"`{build.prefix()}CUBIST_BENCH_REPEATS=1 cargo bench -p cubist-io --bench io`"],
        "raw": {"seconds": st, "read_ratio": read_r, "write_ratio": write_r},
    }


def timed(cmd, env=None):
    """Runs `cmd` under /usr/bin/time -v: wall seconds, CPU seconds, peak RSS bytes."""
    t = time.perf_counter()
    proc = subprocess.run(["/usr/bin/time", "-v", *map(str, cmd)], capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise Failed(f"`{shell(cmd)}` exited with {proc.returncode}:\n{tail(proc.stderr)}")

    def field(name):
        m = re.search(rf"^\s*{re.escape(name)}: ([\d.]+)$", proc.stderr, re.M)
        if not m:
            raise Failed(f"/usr/bin/time printed no `{name}` for `{shell(cmd)}`:\n{tail(proc.stderr)}")
        return float(m[1])

    cpu = field("User time (seconds)") + field("System time (seconds)")
    return {"wall_s": wall, "cpu_s": cpu, "max_rss_bytes": int(field("Maximum resident set size (kbytes)") * 1024)}


def dir_bytes(path):
    return sum(p.stat().st_size for p in Path(path).rglob("*") if p.is_file())


def pipeline_run(exe, config, work, name, extra=()):
    """One `cubist run` with its output, cache and report under `work`; the times of
    /usr/bin/time and the report's own figures."""
    report = work / f"{name}.json"
    cmd = [exe, "run", config, "--set", f"cache.dir={work / 'cache'}", "--set", f"output.path={work / 'out.ply'}"]
    cmd += [*extra, "--report", report]
    got = timed(cmd)
    rep = json.loads(report.read_text())
    got["report_peak_rss_bytes"] = rep.get("peak_rss_bytes")
    got["report_wall_s"] = rep.get("wall_s")
    got["threads"] = rep.get("threads")
    got["stages"] = [
        {"stage": s.get("stage"), "cache": s.get("cache"), "wall_s": s.get("wall_s"), "peak_rss_bytes": s.get("peak_rss_bytes")}
        for s in rep.get("stages", [])
    ]
    return got


PIPELINE_KINDS = {
    "cold": "cold, cache on",
    "cold_off": "cold, cache off",
    "identical": "identical rerun",
    "lambda": "rerun with only `stylize.lambda` changed",
}


def pipeline(build, rounds, work, full):
    exe = build.get("cubist")
    config = ROOT / "configs" / "igea-1m.toml"
    runs = {k: [] for k in PIPELINE_KINDS}
    cache_bytes = []
    input_faces = None
    for r in range(rounds):
        d_on, d_off = work / f"round-{r}-on", work / f"round-{r}-off"
        for d in (d_on, d_off):
            shutil.rmtree(d, ignore_errors=True)
            d.mkdir(parents=True)

        def cache_on():
            runs["cold"].append(pipeline_run(exe, config, d_on, "cold"))
            cache_bytes.append(dir_bytes(d_on / "cache"))
            runs["identical"].append(pipeline_run(exe, config, d_on, "identical"))
            runs["lambda"].append(pipeline_run(exe, config, d_on, "lambda", ["--set", "stylize.lambda=0.4"]))

        def cache_off():
            runs["cold_off"].append(pipeline_run(exe, config, d_off, "cold-off", ["--set", "cache.enabled=false"]))

        for step in (cache_on, cache_off) if r % 2 == 0 else (cache_off, cache_on):
            step()
        if input_faces is None:
            rep = json.loads((d_on / "cold.json").read_text())
            load = next((s for s in rep.get("stages", []) if s.get("stage") == "load"), {})
            input_faces = (load.get("counts") or {}).get("faces_out")
        for d in (d_on, d_off):
            shutil.rmtree(d, ignore_errors=True)
    st = {k: {m: stats([x[m] for x in v]) for m in ("wall_s", "cpu_s", "max_rss_bytes")} for k, v in runs.items()}
    for k, v in runs.items():
        peaks = [x["report_peak_rss_bytes"] for x in v if x["report_peak_rss_bytes"] is not None]
        st[k]["report_peak_rss_bytes"] = stats(peaks) if peaks else None
    cold = [x["wall_s"] for x in runs["cold"]]
    ratios = {
        "cache_on_vs_off": stats([a / b for a, b in zip(cold, [x["wall_s"] for x in runs["cold_off"]])]),
        "lambda_speedup": stats([a / b for a, b in zip(cold, [x["wall_s"] for x in runs["lambda"]])]),
        "identical_speedup": stats([a / b for a, b in zip(cold, [x["wall_s"] for x in runs["identical"]])]),
    }
    per_face = stats([b / input_faces for b in cache_bytes]) if input_faces else None
    mib = lambda x: f"{x / 2**20:.0f}"  # noqa: E731
    rows = []
    for k, label in PIPELINE_KINDS.items():
        rows.append(row3(f"{label}: wall", st[k]["wall_s"], fmt_s))
        rows.append(row3(f"{label}: CPU", st[k]["cpu_s"], fmt_s))
        rows.append(row3(f"{label}: peak RSS, MiB (`time -v`)", st[k]["max_rss_bytes"], mib))
        if st[k]["report_peak_rss_bytes"]:
            rows.append(row3(f"{label}: peak RSS, MiB (the report)", st[k]["report_peak_rss_bytes"], mib))
    rows.append(row3("cache written by a cold run, MiB", stats(cache_bytes), mib))
    if per_face:
        rows.append(row3("cache bytes per input face", per_face, lambda x: f"{x:.0f}"))
    # Per-stage wall of the cold runs, median, and each stage's own peak.
    stage_rows = []
    names = [s["stage"] for s in runs["cold"][0]["stages"]]
    for i, name in enumerate(names):
        walls = [x["stages"][i]["wall_s"] for x in runs["cold"] if x["stages"][i]["wall_s"] is not None]
        peaks = [x["stages"][i]["peak_rss_bytes"] for x in runs["cold"] if x["stages"][i]["peak_rss_bytes"]]
        stage_rows.append(
            [name, fmt_s(statistics.median(walls)) if walls else "", mib(statistics.median(peaks)) if peaks else ""]
        )
    threads = runs["cold"][0]["threads"]
    base = "target/release/cubist run configs/igea-1m.toml --set cache.dir=TMP/cache --set output.path=TMP/out.ply"
    if build.tuned:
        base = base.replace("target/release", "target/tuned/release")
    cmd = f"`{bench_cmd('pipeline')}`"
    faces_m = f"{input_faces / 1e6:.2f}M" if input_faces else "1.07M"
    cold_st = st["cold"]
    return {
        "lead": f"`cubist run configs/igea-1m.toml` ({faces_m} faces, decimated to 20,000, {threads} threads), each run "
        "a fresh process under `/usr/bin/time -v`, output and cache in a temporary directory. Each round makes a "
        "cold run into an empty cache, the identical rerun and the rerun with only `stylize.lambda` changed, and a "
        "cold run with the cache off, alternating which comes first; ratios are taken within each round. The "
        "report's peak is the process's high-water mark, the figure `time -v` reads.",
        "tables": [
            ("Pipeline on the 1M scan", STATS_HEADER, rows),
            (
                "Ratios, median (min-max)",
                ["", "ratio"],
                [
                    ["cold with cache / cold without", ratio_cell(ratios["cache_on_vs_off"])],
                    ["cold / lambda-only rerun", ratio_cell(ratios["lambda_speedup"], "x the speed")],
                    ["cold / identical rerun", ratio_cell(ratios["identical_speedup"], "x the speed")],
                ],
            ),
            ("Cold run by stage (medians; peak RSS at the stage's end, MiB)", ["stage", "wall", "peak RSS"], stage_rows),
        ],
        "headline": [
            [
                f"`cubist run configs/igea-1m.toml`, cold ({faces_m} faces), wall / CPU / peak RSS",
                f"{fmt_s(cold_st['wall_s']['median'])} / {fmt_s(cold_st['cpu_s']['median'])} / "
                f"{mib((cold_st['report_peak_rss_bytes'] or cold_st['max_rss_bytes'])['median'])} MiB",
                f"cache off: {fmt_s(st['cold_off']['wall_s']['median'])}",
                f"{ratios['cache_on_vs_off']['median']:.2f}x the time",
                cmd,
            ],
            [
                "same, rerun with only `stylize.lambda` changed",
                fmt_s(st["lambda"]["wall_s"]["median"]),
                f"the cold run: {fmt_s(cold_st['wall_s']['median'])}",
                faster(ratios["lambda_speedup"]["median"]),
                cmd,
            ],
            [
                "same, identical rerun",
                fmt_s(st["identical"]["wall_s"]["median"]),
                f"the cold run: {fmt_s(cold_st['wall_s']['median'])}",
                faster(ratios["identical_speedup"]["median"], 0),
                cmd,
            ],
        ]
        + (
            [
                [
                    "cache written by the cold run, bytes per input face",
                    f"{per_face['median']:.0f}",
                    "",
                    "",
                    cmd,
                ]
            ]
            if per_face
            else []
        ),
        "commands": [
            f"cold: `{base} --report TMP/cold.json` into an empty TMP",
            "identical rerun: the same command again",
            "lambda-only rerun: the same with `--set stylize.lambda=0.4`",
            "cache off: the same with `--set cache.enabled=false`, into another empty TMP",
        ],
        "raw": {"input_faces": input_faces, "threads": threads, "runs": runs, "stats": st, "ratios": ratios,
                "cache_bytes": stats(cache_bytes), "cache_bytes_per_face": per_face},
    }


def read_binary_ply(path):
    """(V, F) of a binary little-endian PLY of double x y z and uchar-counted int triangles,
    the layout of igea-loop-1m.ply."""
    import numpy as np

    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii")
    nv = int(re.search(r"element vertex (\d+)", header)[1])
    nf = int(re.search(r"element face (\d+)", header)[1])
    if "property double x" not in header or "list uchar int" not in header:
        raise Failed(f"{path}: not the double / uchar-int binary PLY layout the tiling reads")
    V = np.frombuffer(data, dtype="<f8", count=3 * nv, offset=end).reshape(nv, 3)
    F = np.frombuffer(data, dtype=[("n", "u1"), ("i", "<i4", 3)], count=nf, offset=end + 24 * nv)
    if not (F["n"] == 3).all():
        raise Failed(f"{path}: not all faces are triangles")
    return V, F["i"]


def write_tiles(V, F, copies, path):
    """`copies` copies of (V, F) side by side along x, a gap of a fifth of the width apart, as
    one binary PLY: a scan `copies` times as large with the same local detail."""
    import numpy as np

    step = 1.2 * float(V[:, 0].max() - V[:, 0].min())
    Vs = np.concatenate([V + np.array([k * step, 0.0, 0.0]) for k in range(copies)])
    Fs = np.empty(copies * len(F), dtype=[("n", "u1"), ("i", "<i4", 3)])
    Fs["n"] = 3
    Fs["i"] = np.concatenate([F + k * len(V) for k in range(copies)])
    header = (
        f"ply\nformat binary_little_endian 1.0\nelement vertex {len(Vs)}\nproperty double x\nproperty double y\n"
        f"property double z\nelement face {len(Fs)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    with open(path, "wb") as out:
        out.write(header.encode("ascii"))
        out.write(np.ascontiguousarray(Vs, dtype="<f8").tobytes())
        out.write(Fs.tobytes())


SCALING_COPIES = [1, 2, 4, 8]


def scaling(build, rounds, work, full):
    """The cold pipeline against the input's size (1, 2, 4 and 8 copies of the 1M scan), and
    each stage's wall with two threads against one on the 1M scan."""
    exe = build.get("cubist")
    config = ROOT / "configs" / "igea-1m.toml"
    V, F = read_binary_ply(IGEA_1M)
    inputs = {}
    for k in SCALING_COPIES:
        inputs[k] = work / f"igea-x{k}.ply"
        write_tiles(V, F, k, inputs[k])
    by_size = {k: [] for k in SCALING_COPIES}
    by_threads = {1: [], 2: []}
    for r in range(rounds):
        order = SCALING_COPIES if r % 2 == 0 else SCALING_COPIES[::-1]
        for k in order:
            d = work / f"run-x{k}"
            shutil.rmtree(d, ignore_errors=True)
            d.mkdir()
            by_size[k].append(pipeline_run(exe, config, d, "cold", ["--set", f"input.path={inputs[k]}"]))
            shutil.rmtree(d, ignore_errors=True)
        for t in (1, 2) if r % 2 == 0 else (2, 1):
            d = work / f"run-t{t}"
            shutil.rmtree(d, ignore_errors=True)
            d.mkdir()
            env = dict(os.environ, RAYON_NUM_THREADS=str(t))
            report = d / "cold.json"
            cmd = [exe, "run", config, "--set", f"cache.dir={d / 'cache'}", "--set", f"output.path={d / 'out.ply'}",
                   "--set", "cache.enabled=false", "--report", report]
            got = timed(cmd, env=env)
            got["stages"] = {s["stage"]: s.get("wall_s") for s in json.loads(report.read_text()).get("stages", [])}
            by_threads[t].append(got)
            shutil.rmtree(d, ignore_errors=True)
    faces = {k: k * len(F) for k in SCALING_COPIES}
    mib = lambda x: f"{x / 2**20:.0f}"  # noqa: E731
    rows, fit_x, fit_y = [], [], []
    for k in SCALING_COPIES:
        wall = stats([x["wall_s"] for x in by_size[k]])
        cpu = stats([x["cpu_s"] for x in by_size[k]])
        peak = stats([x["report_peak_rss_bytes"] or x["max_rss_bytes"] for x in by_size[k]])
        fit_x += [faces[k] / 1e6] * len(wall["samples"])
        fit_y += wall["samples"]
        rows.append([f"{faces[k] / 1e6:.2f}M ({k} x)", fmt_s(wall["median"]), fmt_s(cpu["median"]), mib(peak["median"]),
                     f"{peak['median'] / faces[k]:.0f}", str(len(wall["samples"]))])
    # Least squares wall = a + b * (millions of faces).
    n = len(fit_x)
    mx, my = sum(fit_x) / n, sum(fit_y) / n
    sxx = sum((x - mx) ** 2 for x in fit_x)
    b = sum((x - mx) * (y - my) for x, y in zip(fit_x, fit_y)) / sxx if sxx else 0.0
    a = my - b * mx
    stage_names = list(by_threads[1][0]["stages"])
    thread_rows = []
    for name in stage_names:
        one = [x["stages"][name] for x in by_threads[1] if x["stages"].get(name)]
        two = [x["stages"][name] for x in by_threads[2] if x["stages"].get(name)]
        if one and two:
            m1, m2 = statistics.median(one), statistics.median(two)
            thread_rows.append([name, fmt_s(m1), fmt_s(m2), f"{m1 / m2:.2f}x"])
    w1 = statistics.median([x["wall_s"] for x in by_threads[1]])
    w2 = statistics.median([x["wall_s"] for x in by_threads[2]])
    thread_rows.append(["whole run (process wall)", fmt_s(w1), fmt_s(w2), f"{w1 / w2:.2f}x"])
    largest = SCALING_COPIES[-1]
    big = by_size[largest]
    big_wall = statistics.median([x["wall_s"] for x in big])
    big_peak = statistics.median([x["report_peak_rss_bytes"] or x["max_rss_bytes"] for x in big])
    one_wall = statistics.median([x["wall_s"] for x in by_size[1]])
    cmd = f"`{bench_cmd('scaling')}`"
    return {
        "lead": "The cold `cubist run configs/igea-1m.toml` (decimated to 20,000 faces) on 1, 2, 4 and 8 copies of the "
        "1M scan side by side in one binary PLY (the copies a fifth of their width apart: the same detail, a larger "
        "scan), each run a fresh process under `/usr/bin/time -v` with an empty cache, sizes alternated in order "
        "round by round; the cost per million faces is the least-squares line through every sample. Then the 1M "
        "scan with the cache off on one thread and on two (`RAYON_NUM_THREADS`), alternated: each stage's wall "
        "from the report, so a stage that does not scale shows on its own.",
        "tables": [
            ("Cold run against the input's size (medians)", ["input faces", "wall", "CPU", "peak RSS, MiB",
                                                              "peak bytes per face", "n"], rows),
            ("Fitted cost", ["", "value"], [["wall = a + b x (millions of faces)", f"a = {a:.2f} s, b = {b:.2f} s"]]),
            ("Each stage on one thread and on two, 1M scan, cache off (medians)",
             ["stage", "one thread", "two threads", "speed-up"], thread_rows),
        ],
        "headline": [
            [
                f"`cubist run`, cold, {faces[largest] / 1e6:.1f}M faces ({largest} copies of the 1M scan), wall / peak RSS",
                f"{fmt_s(big_wall)} / {mib(big_peak)} MiB ({big_peak / faces[largest]:.0f} bytes per face)",
                f"the 1M scan, same run: {fmt_s(one_wall)}; fitted {a:.2f} s + {b:.2f} s per million faces",
                f"{big_wall / one_wall:.1f}x the time for {largest}x the faces",
                cmd,
            ],
        ],
        "commands": [
            "inputs: `igea-loop-1m.ply` tiled 1, 2, 4 and 8 times along x (`write_tiles` in scripts/bench.py)",
            "each: `target/release/cubist run configs/igea-1m.toml --set input.path=TILES --set cache.dir=TMP/cache "
            "--set output.path=TMP/out.ply --report TMP/cold.json` into an empty TMP",
            "threads: `RAYON_NUM_THREADS=1` and `=2` with `--set cache.enabled=false`",
        ],
        "raw": {"faces": faces, "by_size": by_size, "by_threads": by_threads, "fit": {"a_s": a, "b_s_per_mface": b}},
    }


BATCH_ROUND = re.compile(r"^round \d+: run in turn (?P<seq>[\d.]+) s, batch --jobs 2 (?P<bat>[\d.]+) s$", re.M)
BATCH_UP_TO_DATE = re.compile(r"^up-to-date batch of 100 scans: min (?P<min>[\d.]+) s, median (?P<med>[\d.]+) s$", re.M)
BATCH_COLLECTION = re.compile(r"^collection: (?P<what>.+)$", re.M)


def batch(build, rounds, work, full):
    """`crates/cli/examples/bench_batch.rs`: 16 scans of 20k-270k faces, `cubist run` on each
    in turn against `cubist batch --jobs 2`, alternated rounds from empty caches; then an
    up-to-date batch of 100 scans."""
    build.get("cubist")
    exe = build.get("bench_batch")
    proc = subprocess.run([exe, "--rounds", str(rounds), "--dir", work], capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        raise Failed(f"`{shell([exe, '--rounds', rounds])}` exited with {proc.returncode}:\n{tail(proc.stderr)}")
    found = [(float(m["seq"]), float(m["bat"])) for m in BATCH_ROUND.finditer(proc.stdout)]
    up = BATCH_UP_TO_DATE.search(proc.stdout)
    what = BATCH_COLLECTION.search(proc.stdout)
    if not found or not up:
        raise Failed(f"bench_batch printed no rounds:\n{tail(proc.stdout)}")
    seq, bat = stats([a for a, _ in found]), stats([b for _, b in found])
    ratio = stats([a / b for a, b in found])
    cmd = f"`{bench_cmd('batch')}`"
    return {
        "lead": f"{what['what'] if what else '16 scans'}: each round runs `cubist run` on every scan one after "
        "another (each run on all cores) and `cubist batch --jobs 2` (two one-thread workers), from empty caches, "
        "alternating which goes first; the ratio is taken within each round. Then `cubist batch` over 100 small "
        "scans whose outputs are all up to date.",
        "tables": [
            ("Collection wall time", STATS_HEADER,
             [row3("`cubist run` on each in turn", seq, fmt_s), row3("`cubist batch --jobs 2`", bat, fmt_s)]),
            ("Ratio, median (min-max)", ["", "ratio"], [["in turn / batch", ratio_cell(ratio, "x the throughput")]]),
            ("Up to date", ["", "min", "median"],
             [["batch of 100 up-to-date scans", fmt_s(float(up["min"])), fmt_s(float(up["med"]))]]),
        ],
        "headline": [
            [
                "`cubist batch --jobs 2`, 16 scans of 20k-270k faces, wall",
                fmt_s(bat["median"]),
                f"`cubist run` on each in turn: {fmt_s(seq['median'])}",
                f"{ratio['median']:.2f}x the throughput",
                cmd,
            ],
        ],
        "commands": [f"`cargo build --release -p cubist --example bench_batch --bin cubist && "
                     f"target/release/examples/bench_batch --rounds {rounds}`"],
        "raw": {"rounds": found, "up_to_date_s": [float(up["min"]), float(up["med"])], "stdout": proc.stdout},
    }


def demo(build, rounds, work, full):
    exe = build.get("cubist")
    config = ROOT / "configs" / "demo.toml"
    samples = []
    for r in range(rounds):
        d = work / f"demo-{r}"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        samples.append(pipeline_run(exe, config, d, "demo", ["--set", f"report.preview={d / 'preview.png'}"]))
        shutil.rmtree(d, ignore_errors=True)
    wall, cpu = stats([x["wall_s"] for x in samples]), stats([x["cpu_s"] for x in samples])
    rss = stats([x["max_rss_bytes"] for x in samples])
    mib = lambda x: f"{x / 2**20:.0f}"  # noqa: E731
    return {
        "lead": "The README's demo job, `cubist run configs/demo.toml` (the 20,480-face creature decimated to 5,000 "
        "faces, stylized, upsampled, written with its preview), cold into an empty cache, one fresh process per sample.",
        "tables": [
            (
                "Demo job",
                STATS_HEADER,
                [row3("wall", wall, fmt_s), row3("CPU", cpu, fmt_s), row3("peak RSS, MiB", rss, mib)],
            )
        ],
        "headline": [
            [
                "demo job `configs/demo.toml` (20k faces), cold, wall / CPU",
                f"{fmt_s(wall['median'])} / {fmt_s(cpu['median'])}",
                "",
                "",
                f"`{bench_cmd('demo')}`",
            ]
        ],
        "commands": [
            "`target/release/cubist run configs/demo.toml --set cache.dir=TMP/cache --set output.path=TMP/out.ply "
            "--set report.preview=TMP/preview.png --report TMP/demo.json` into an empty TMP"
        ],
        "raw": {"runs": samples, "wall_s": wall, "cpu_s": cpu, "max_rss_bytes": rss},
    }


NEEDS = {
    "decimation": ["decimate_file"],
    "stylize": ["stylize_bench"],
    "upsample": ["upsample_bench"],
    "io": ["io_bench"],
    "pipeline": ["cubist"],
    "scaling": ["cubist"],
    "batch": ["cubist", "bench_batch"],
    "demo": ["cubist"],
}
TITLES = {
    "decimation": "Decimation: cubist, fast-simplification and pymeshlab",
    "stylize": "Stylization against the authors' program",
    "upsample": "Upsampling",
    "io": "Reading and writing PLY",
    "pipeline": "The pipeline on the 1M scan: cold, cached, rerun",
    "scaling": "The pipeline against the input's size, and on two threads",
    "batch": "Many scans: `cubist batch --jobs 2` against `cubist run` on each in turn",
    "demo": "The demo job",
}


# ---------------------------------------------------------------------------------------------
# The documents


def md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in rows]
    return "\n".join(lines)


HEADLINE_HEADER = ["what", "cubist", "anchor (same run)", "ratio", "command"]


def headline_table(results):
    rows = []
    for name in COMPARISONS:
        res = results.get(name)
        if res is None:
            continue
        if res.get("status") == "failed":
            rows.append([TITLES[name], "failed (see docs/benchmarks.md)", "", "", f"`{bench_cmd(name)}`"])
        else:
            rows += res["headline"]
    return md_table(HEADLINE_HEADER, rows)


def render_md(meta, results):
    m, g, b = meta["machine"], meta["git"], meta["build"]
    out = [
        "# Benchmarks",
        "",
        f"Generated by `.venv/bin/python scripts/bench.py --{meta['mode']}`"
        f"{' --tuned' if b['flavour'] == 'tuned' else ''} (`--quick` or `--full`); do not edit by hand. "
        "Raw samples: `docs/benchmarks.json`. Every ratio is taken between measurements made side by side in "
        "the same run, interleaved; absolute times drift with the host, ratios are what to compare.",
        "",
        "## Machine and build",
        "",
        md_table(
            ["", ""],
            [
                ["CPU", m["cpu"] or "unknown"],
                ["cores", str(m["cores"])],
                ["memory", f"{m['memory_gib']} GiB"],
                ["kernel", m["kernel"]],
                ["commit", f"{g['commit']}{' (dirty tree)' if g['dirty'] else ''}"],
                ["rustc", meta["rustc"] or "unknown"],
                [
                    "build",
                    f"{b['flavour']}, release"
                    + (f", `RUSTFLAGS=\"{b['rustflags']}\"`, `CARGO_TARGET_DIR={b['target_dir']}`" if b["rustflags"] else ""),
                ],
                ["mode", f"--{meta['mode']}: " + ", ".join(f"{k} {v}" for k, v in meta["rounds"].items()) + " rounds"],
            ],
        ),
        "",
        "## Headline numbers",
        "",
        "The README's Performance table is a copy of this one.",
        "",
        headline_table(results),
    ]
    for name in COMPARISONS:
        res = results.get(name)
        if res is None:
            continue
        out += ["", f"## {TITLES[name]}", ""]
        if res.get("status") == "failed":
            out += ["**Failed:**", "", "```text", res["error"], "```"]
            continue
        out.append(res["lead"])
        for title, header, rows in res["tables"]:
            out += ["", f"{title}:", "", md_table(header, rows)]
        out += ["", "Commands:", ""] + [f"- {c}" for c in res["commands"]]
    return "\n".join(out) + "\n"


def update_readme(table):
    text = README.read_text()
    start, end = text.find(MARK_START), text.find(MARK_END)
    if start < 0 or end < start:
        print(f"bench: README.md has no {MARK_START} ... {MARK_END} markers; not updated", file=sys.stderr)
        return
    text = text[: start + len(MARK_START)] + "\n" + table + "\n" + text[end:]
    README.write_text(text)


# ---------------------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--quick", action="store_true", help="the README's numbers, in under 10 minutes on 2 cores")
    mode.add_argument("--full", action="store_true", help="more repeats")
    ap.add_argument("--tuned", action="store_true", help=f'build with RUSTFLAGS="{TUNED_RUSTFLAGS}" in target/tuned')
    ap.add_argument("--only", help=f"comma-separated subset of {','.join(COMPARISONS)} (writes nothing to docs/)")
    ap.add_argument("--rounds", type=int, help="rounds for every comparison, overriding the mode's")
    ap.add_argument("--dry-run", action="store_true", help="print the plan (builds and comparisons) and stop")
    ap.add_argument("--out", help="write the .md and .json here instead of docs/ (the README is then left alone)")
    args = ap.parse_args()
    mode_name = "quick" if args.quick else "full"
    chosen = COMPARISONS
    if args.only:
        chosen = [c.strip() for c in args.only.split(",") if c.strip()]
        unknown = [c for c in chosen if c not in COMPARISONS]
        if unknown:
            ap.error(f"unknown comparison(s) {', '.join(unknown)}; choose from {', '.join(COMPARISONS)}")
    rounds = {c: args.rounds or MODES[mode_name][c] for c in chosen}
    build = Build(args.tuned)
    needed = sorted({a for c in chosen for a in NEEDS[c]})
    if args.dry_run:
        print(f"mode {mode_name}, build {build.describe()['flavour']}")
        print(f"build: {build.prefix()}{shell(build.plan(needed))}")
        for c in chosen:
            print(f"run {c}: {rounds[c]} rounds")
        return

    missing = [m for m in NEEDED_MESHES if not (MESHES / m).exists()]
    if missing:
        sys.exit(f"bench.py needs the shared meshes in {MESHES} (../shared/meshes from the repository root); missing: {', '.join(missing)}")
    if not shutil.which("cargo"):
        sys.exit("bench.py needs cargo on PATH")
    if not Path("/usr/bin/time").exists() and any(c in chosen for c in ("pipeline", "demo")):
        sys.exit("bench.py needs /usr/bin/time (GNU time, `apt-get install time`) for the pipeline's CPU and peak memory")

    started = time.perf_counter()
    meta = {
        "generated_by": f"scripts/bench.py --{mode_name}" + (" --tuned" if args.tuned else ""),
        "mode": mode_name,
        "rounds": rounds,
        "machine": machine(),
        "git": git_state(),
        "rustc": rustc_version(),
        "build": build.describe(),
    }
    build.build(needed)
    meta["build"]["command"] = build.command
    results = {}
    with tempfile.TemporaryDirectory(prefix="cubist-bench-") as tmp:
        for c in chosen:
            work = Path(tmp) / c
            work.mkdir()
            t = time.perf_counter()
            print(f"bench: {c} ({rounds[c]} rounds)", file=sys.stderr, flush=True)
            try:
                res = globals()[c](build, rounds[c], work, mode_name == "full")
                res["status"] = "ok"
            except Failed as e:
                res = {"status": "failed", "error": str(e)}
            except Exception as e:  # a bug or an unexpected output: report it, keep going
                res = {"status": "failed", "error": f"{type(e).__name__}: {e}\n{tail(traceback.format_exc())}"}
            res["seconds"] = time.perf_counter() - t
            print(f"bench: {c} {res['status']} in {res['seconds']:.0f} s", file=sys.stderr, flush=True)
            if res["status"] == "failed":
                print(res["error"], file=sys.stderr)
            results[c] = res
    meta["seconds"] = time.perf_counter() - started
    md = render_md(meta, results)
    raw = dict(meta)
    raw["comparisons"] = {
        c: {k: v for k, v in r.items() if k in ("status", "error", "raw", "commands", "seconds")} for c, r in results.items()
    }
    if args.out or args.only:
        out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="cubist-bench-out-"))
        out.mkdir(parents=True, exist_ok=True)
        (out / "benchmarks.md").write_text(md)
        (out / "benchmarks.json").write_text(json.dumps(raw, indent=1, default=str) + "\n")
        print(f"bench: wrote {out / 'benchmarks.md'} and {out / 'benchmarks.json'}", file=sys.stderr)
    else:
        DOC.write_text(md)
        RAW.write_text(json.dumps(raw, indent=1, default=str) + "\n")
        update_readme(headline_table(results))
        print(f"bench: wrote {DOC.relative_to(ROOT)}, {RAW.relative_to(ROOT)} and README.md's table", file=sys.stderr)
    print(f"bench: {meta['seconds']:.0f} s in all", file=sys.stderr)


if __name__ == "__main__":
    ensure_venv(sys.argv[1:])
    main()
