#!/usr/bin/env python3
"""The bench suite: pbgi's presets against Blender Cycles at equal error (bench/suite/run.sh is
the entry point and documents the flags; this file does the work). Python 3 standard library,
Blender (`blender`), pbgi's CLI and daemon.

For each scene and bounce count:
  reference  Cycles at --ref-spp (4096) with --ref-threads (2), cached under
             build/bench/cache/cycles_<scene>_<sha12>_<size>_b<N>_<spp>spp.exr (never remade
             while the scene's bytes are the same);
  pt-ref     with --pt-ref SCENES, those scenes' pbgi rows are judged against pbgi's own path
             tracer instead (the glTF BRDF exactly; Cycles' Principled BSDF is another model):
             --pt-ref-seeds (4) renders of --ref-spp each (seeds 7, 8, ...), averaged by oiiotool,
             cached as build/bench/cache/pt_<scene>_<sha12>_<size>_b<N>_<spp>x<seeds>.exr (by scene
             bytes, like Cycles'; delete it after a path tracer change). Cycles' ladder stays
             against its own reference, so the ratio compares each renderer's time to its error
             against its own model's converged image;
  cycles     one thread: an spp ladder (16 ... 512) and adaptive sampling (thresholds 0.1 ...
             0.003, at most 1024 spp) as a second curve; time = the CPU time of Cycles' render
             call (RENDER_CPU_SECONDS: scene sync + path tracing, not Blender's start-up), the
             seed differs from the reference's; cached per scene/spp/bounces under
             build/bench/suite/cycles/ (--fresh-cycles re-times them);
  pbgi       presets draft, preview, final and the defaults, one thread:
               cold = user + sys CPU of the whole `pbgi render` process (wait4 rusage: start-up,
                      load, Step I, Step II, EXR write, exit);
               warm = the CPU time pbgid (--threads 1 --workers 1) spends on a job rendering the
                      scene's camera after another job with another camera (a look_at camera
                      from the scene's bounds centre) baked and cached its point cloud: the
                      daemon process's utime + stime from /proc, read before the submission and
                      after the job completed (so it also counts the job's HTTP handling, scene
                      lookup and EXR encode; Step I is a cache hit, checked);
             errors from `pbgi compare --json` against the reference (rel_mse, and block_8 /
             block_16 / fireflies when the compare tool reports them).
  ratio      Cycles' time at pbgi's relMSE, log-log interpolated between the two ladder points
             that bracket it, the faster of the fixed-spp and adaptive curves (a curve that
             brackets the error wins over one that would be extrapolated; when neither does, the
             nearest segment is extended and the figure marked "*"), divided by pbgi's time.

Medians: each point runs up to --repeats times while its runs total under 10 s CPU (at least
once). Results: bench/results/suite_<scene>_b<N>.csv and bench/results/suite.md.
"""
import argparse
import csv
import datetime
import hashlib
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PEER = os.path.join(ROOT, "bench", "cycles", "cycles_render.py")

SCENES = ["cornell", "cornell_small", "bright_emitter", "sun_room", "indirect", "interior",
          "glossy", "caustic"]
PRESETS = [("draft", {"preset": "draft"}), ("preview", {"preset": "preview"}),
           ("final", {"preset": "final"}), ("defaults", {})]
LADDER = [16, 32, 64, 128, 256, 512]
ADAPTIVE = [0.1, 0.03, 0.01, 0.003]
ADAPTIVE_MAX_SPP = 1024
BLOCK_KEYS = ("block_8", "block_16", "fireflies")


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def sha12(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()[:12]


def run_rusage(cmd, **kw):
    """Runs cmd; returns (returncode, cpu seconds user + sys of the child, stdout text)."""
    out = tempfile.TemporaryFile()
    p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, **kw)
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    out.seek(0)
    text = out.read().decode(errors="replace")
    return p.returncode, ru.ru_utime + ru.ru_stime, text


def nice_cmd(a):
    return ["nice", "-n", str(a.nice)] if a.nice else []


# ------------------------------------------------------------------------------------------
# scenes


def scene_file(a, name):
    if name == "large":
        path = os.path.join(a.work, "large_mesh.glb")
        if not os.path.exists(path):
            subprocess.run([sys.executable, os.path.join(ROOT, "examples", "make_large_mesh.py"),
                            path], check=True)
        return path
    path = os.path.join(ROOT, "examples", name + ".gltf")
    if not os.path.exists(path):
        raise SystemExit("no scene %s (examples/%s.gltf)" % (name, name))
    return path


def scene_centre(path):
    """The centre of the scene's POSITION accessor bounds (glTF JSON; nodes assumed identity)."""
    with open(path, "rb") as f:
        raw = f.read()
    if raw[:4] == b"glTF":
        n = int.from_bytes(raw[12:16], "little")
        doc = json.loads(raw[20:20 + n])
    else:
        doc = json.loads(raw)
    lo, hi = [1e30] * 3, [-1e30] * 3
    for m in doc.get("meshes", []):
        for p in m["primitives"]:
            acc = doc["accessors"][p["attributes"]["POSITION"]]
            if "min" in acc:
                lo = [min(x, y) for x, y in zip(lo, acc["min"])]
                hi = [max(x, y) for x, y in zip(hi, acc["max"])]
    return [(x + y) / 2 for x, y in zip(lo, hi)], [y - x for x, y in zip(lo, hi)]


# ------------------------------------------------------------------------------------------
# Cycles


def cycles_render(a, scene, out, spp, bounces, threads, seed, adaptive=0.0):
    cmd = nice_cmd(a) + ["blender", "-b", "--factory-startup", "-noaudio", "--python", PEER,
                         "--", scene, out, "--spp", str(spp), "--bounces", str(bounces),
                         "--res", str(a.size), "--threads", str(threads), "--seed", str(seed)]
    if adaptive:
        cmd += ["--adaptive-threshold", str(adaptive)]
    rc, _, text = run_rusage(cmd)
    m = re.search(r"RENDER_CPU_SECONDS ([0-9.]+)", text)
    w = re.search(r"RENDER_SECONDS ([0-9.]+)", text)
    if rc != 0 or not m or not os.path.exists(out):
        raise RuntimeError("Cycles failed (%d) on %s:\n%s" % (rc, scene, text[-3000:]))
    return float(m.group(1)), float(w.group(1))


def reference(a, name, scene, bounces):
    ref = os.path.join(a.cache, "cycles_%s_%s_%d_b%d_%dspp.exr" % (
        name, sha12(scene), a.size, bounces, a.ref_spp))
    if os.path.exists(ref):
        return ref
    log("  reference: Cycles %d spp, %d threads -> %s" % (a.ref_spp, a.ref_threads, ref))
    tmp = ref + ".tmp.exr"
    cpu, wall = cycles_render(a, scene, tmp, a.ref_spp, bounces, a.ref_threads, 7)
    os.replace(tmp + ".json", ref + ".json")
    os.replace(tmp, ref)
    log("  reference done: %.0f s CPU, %.0f s wall" % (cpu, wall))
    return ref


def pt_reference(a, name, scene, bounces):
    ref = os.path.join(a.cache, "pt_%s_%s_%d_b%d_%dx%d.exr" % (
        name, sha12(scene), a.size, bounces, a.ref_spp, a.pt_ref_seeds))
    if os.path.exists(ref):
        return ref
    log("  reference: pbgi path tracer %d x %d spp -> %s" % (a.pt_ref_seeds, a.ref_spp, ref))
    parts = []
    for k in range(a.pt_ref_seeds):
        parts.append(ref + ".%d.exr" % k)
        rc, _, text = run_rusage(nice_cmd(a) + [
            a.pbgi, "render", scene, "-o", parts[-1], "--width", str(a.size), "--height",
            str(a.size), "--threads", str(a.ref_threads), "-q", "--method", "pathtrace", "--spp",
            str(a.ref_spp), "--set", "bounces=%d" % bounces, "--set", "seed=%d" % (7 + k)])
        if rc != 0:
            raise RuntimeError("pbgi path tracer failed (%d) on %s:\n%s" % (rc, scene, text))
    cmd = ["oiiotool"] + parts[:1] + sum([[p, "--add"] for p in parts[1:]], [])
    subprocess.run(cmd + ["--mulc", repr(1.0 / len(parts)), "-d", "float", "-o", ref], check=True)
    for p in parts:
        os.remove(p)
    return ref


def compare(a, image, ref):
    r = subprocess.run([a.compare, "compare", image, ref, "--json"], capture_output=True,
                       text=True)
    if not r.stdout.strip():
        raise RuntimeError("pbgi compare failed: %s" % r.stderr)
    return json.loads(r.stdout)


def metrics_row(m):
    row = {"rel_mse": m["rel_mse"], "rmse": m.get("rmse"),
           "mean_abs_rel_error": m.get("mean_abs_rel_error")}
    for k in BLOCK_KEYS:
        if k in m:
            row[k] = json.dumps(m[k], sort_keys=True) if isinstance(m[k], (dict, list)) else m[k]
    return row


def repeat(a, once):
    """Runs once() (returns cpu seconds, extra) up to a.repeats times while the runs total under
    10 s; returns (median cpu, [cpus], extra of the first run)."""
    cpus, first = [], None
    for i in range(a.repeats):
        cpu, extra = once(i)
        cpus.append(cpu)
        if first is None:
            first = extra
        if sum(cpus) > 10.0:
            break
    return statistics.median(cpus), cpus, first


def cycles_series(a, scene, bounces, items):
    """Renders items [(out, spp, threshold)] in one Blender process (one thread, seed 0); returns
    [(cpu, wall)] of each render call."""
    first, rest = items[0], items[1:]
    cmd = nice_cmd(a) + ["blender", "-b", "--factory-startup", "-noaudio", "--python", PEER,
                         "--", scene, first[0], "--spp", str(first[1]), "--bounces", str(bounces),
                         "--res", str(a.size), "--threads", "1", "--seed", "0", "--series",
                         json.dumps([{"out": o, "spp": n, "adaptive_threshold": t}
                                     for o, n, t in rest])]
    if first[2]:
        cmd += ["--adaptive-threshold", str(first[2])]
    rc, _, text = run_rusage(cmd)
    res = [json.loads(l.split(" ", 1)[1]) for l in text.splitlines()
           if l.startswith("SERIES_RESULT ")]
    if rc != 0 or len(res) != len(items):
        raise RuntimeError("Cycles failed (%d) on %s:\n%s" % (rc, scene, text[-3000:]))
    return [(r["cpu"], r["wall"]) for r in res]


def cycles_points(a, name, scene, bounces, ref):
    """The ladder and the adaptive curve, each point cached by scene bytes and settings. All
    points render once in one Blender process, then those under 3.3 s again (a.repeats - 1
    times) in a second one; the median is kept."""
    d = os.path.join(a.work, "cycles")
    os.makedirs(d, exist_ok=True)
    key = "%s_%s_%d_b%d" % (name, sha12(scene), a.size, bounces)
    specs = [("spp", spp, 0.0) for spp in a.ladder] + \
            [("adaptive", ADAPTIVE_MAX_SPP, t) for t in a.adaptive]
    points, todo = {}, []
    for curve, spp, thr in specs:
        tag = "%s_%s_%d_%g" % (key, curve, spp, thr)
        cached = os.path.join(d, tag + ".json")
        if os.path.exists(cached) and not a.fresh_cycles:
            p = json.load(open(cached))
            if p.get("reference") == os.path.basename(ref):
                points[tag] = p
                continue
        todo.append((tag, curve, spp, thr))
    if todo:
        t0 = time.time()
        runs = {t[0]: [] for t in todo}
        exr = {t[0]: os.path.join(d, t[0] + ".exr") for t in todo}
        for tag, r in zip(runs, cycles_series(a, scene, bounces,
                                              [(exr[t[0]], t[2], t[3]) for t in todo])):
            runs[tag].append(r)
        again = [t for t in todo if runs[t[0]][0][0] < 3.3] * max(0, a.repeats - 1)
        if again:
            tmp = [(os.path.join(d, "repeat_%d.exr" % i), t[2], t[3]) for i, t in enumerate(again)]
            for t, r in zip(again, cycles_series(a, scene, bounces, tmp)):
                runs[t[0]].append(r)
            for o, _, _ in tmp:
                os.remove(o)
        log("  cycles: %d points in %.0f s" % (len(todo), time.time() - t0))
        for tag, curve, spp, thr in todo:
            cpus = [r[0] for r in runs[tag]]
            label = "%d spp" % spp if curve == "spp" else "adaptive %g (max %d)" % (thr, spp)
            p = {"renderer": "cycles", "curve": curve, "label": label, "spp": spp,
                 "threshold": thr, "cpu_s": statistics.median(cpus), "cpu_runs": cpus,
                 "wall_s": statistics.median(r[1] for r in runs[tag]),
                 "reference": os.path.basename(ref),
                 "measured": datetime.datetime.utcnow().isoformat(timespec="seconds") + "Z"}
            p.update(metrics_row(compare(a, exr[tag], ref)))
            json.dump(p, open(os.path.join(d, tag + ".json"), "w"), indent=1)
            log("  cycles %-24s CPU %7.2f s relMSE %.3e" % (label, p["cpu_s"], p["rel_mse"]))
            points[tag] = p
    order = ["%s_%s_%d_%g" % (key, c, n, t) for c, n, t in specs]
    return [points[t] for t in order]


def front(curve):
    """The curve's (log relMSE, log time) points that no cheaper point beats on error, by
    time: repeats of a capped adaptive run or timing noise can make a later point both slower
    and no better, and such a point would bend the interpolation backwards."""
    pts = sorted((float(p["cpu_s"]), float(p["rel_mse"])) for p in curve
                 if float(p["rel_mse"]) > 0 and float(p["cpu_s"]) > 0)
    out, best = [], math.inf
    for t, e in pts:
        if e < best:
            out.append((math.log(e), math.log(t)))
            best = e
    return out


def time_at(curve, err):
    """Cycles' CPU time at relMSE err on a (cpu_s, rel_mse) curve: log-log interpolation between
    the two points of its front (see front) that bracket err; outside them, a least-squares
    power law through the three front points at that end (only when time falls as error rises).
    Returns (time, extrapolated) or (None, None)."""
    pts = front(curve)
    if len(pts) < 2:
        return None, None
    le = math.log(err)
    for (e0, t0), (e1, t1) in zip(pts, pts[1:]):  # error falls, time rises along the front
        if e1 <= le <= e0:
            return math.exp(t0 + (t1 - t0) * (le - e0) / (e1 - e0)), False
    end = pts[:3] if le > pts[0][0] else pts[-3:]
    n = len(end)
    me, mt = sum(e for e, _ in end) / n, sum(t for _, t in end) / n
    see = sum((e - me) ** 2 for e, _ in end)
    if see <= 0:
        return None, None
    slope = sum((e - me) * (t - mt) for e, t in end) / see
    if slope >= 0:
        return None, None
    return math.exp(mt + slope * (le - me)), True


def add_ratios(row, ladder, adaptive):
    """Cycles' time at the row's relMSE (cold image) and warm relMSE, and the speed ratios."""
    for k in ("cycles_equal_s", "cycles_equal_curve", "cycles_equal_extrapolated", "cold_ratio",
              "warm_ratio", "warm_extrapolated"):
        row.pop(k, None)
    for curve_name, curve in (("spp", ladder), ("adaptive", adaptive)):
        t, ex = time_at(curve, float(row["rel_mse"]))
        row["cycles_%s_s" % curve_name] = t
        row["cycles_%s_extrapolated" % curve_name] = ex
    cands = pick([(row["cycles_%s_s" % c], row["cycles_%s_extrapolated" % c], c)
                  for c in ("spp", "adaptive") if row["cycles_%s_s" % c] is not None])
    if cands:
        t, ex, c = min(cands)
        row.update({"cycles_equal_s": t, "cycles_equal_curve": c, "cycles_equal_extrapolated": ex,
                    "cold_ratio": t / float(row["cpu_s"])})
    warm = row.get("warm_cpu_s")
    if warm not in (None, "") and float(warm) > 0:
        # at the warm image's own error (the same image when the daemon renders what the CLI does)
        wc = pick([c for c in (time_at(cv, float(row["warm_rel_mse"])) for cv in (ladder, adaptive))
                   if c[0] is not None])
        if wc:
            tw, exw = min(wc)
            row["warm_ratio"] = tw / float(warm)
            row["warm_extrapolated"] = exw


# ------------------------------------------------------------------------------------------
# pbgi


def settings_args(settings, bounces):
    args = ["--set", "bounces=%d" % bounces]
    for k, v in settings.items():
        args += ["--set", "%s=%s" % (k, v)]
    return args


def pbgi_cold(a, scene, bounces, settings, exr, stats):
    def once(i):
        cmd = nice_cmd(a) + [a.pbgi, "render", scene, "-o", exr, "--width", str(a.size),
                             "--height", str(a.size), "--threads", "1", "--stats", stats] + \
            settings_args(settings, bounces)
        rc, cpu, text = run_rusage(cmd)
        if rc != 0:
            raise RuntimeError("pbgi render failed (%d): %s\n%s" % (rc, " ".join(cmd), text))
        s = json.load(open(stats))
        return cpu, s

    return repeat(a, once)


class Daemon:
    """pbgid --threads 1 --workers 1 on a free port, a fresh data folder; curl for HTTP."""

    def __init__(self, a):
        self.a = a
        self.dir = tempfile.mkdtemp(prefix="pbgi-suite-", dir=a.work)
        port_file = os.path.join(self.dir, "port")
        self.logf = open(os.path.join(self.dir, "log"), "w")
        self.proc = subprocess.Popen(nice_cmd(a) + [
            a.pbgid, "--listen", "127.0.0.1:0", "--port-file", port_file, "--data-dir",
            os.path.join(self.dir, "data"), "--threads", "1", "--workers", "1",
            "--job-retention", "0"], stdout=self.logf, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        while time.time() < deadline and not os.path.exists(port_file):
            if self.proc.poll() is not None:
                raise RuntimeError("pbgid exited: see %s/log" % self.dir)
            time.sleep(0.05)
        time.sleep(0.1)
        self.port = int(open(port_file).read())
        self.pid = self.proc.pid  # nice -n execs pbgid in place: the pid is the daemon's

    def cpu(self):
        with open("/proc/%d/stat" % self.pid) as f:
            fields = f.read().rsplit(")", 1)[1].split()
        tick = os.sysconf("SC_CLK_TCK")
        return (int(fields[11]) + int(fields[12])) / tick  # utime, stime

    def curl(self, path, data=None, ctype=None, out=None):
        cmd = ["curl", "-sS", "--max-time", "3600", "-H", "Expect:"]
        if data is not None:
            cmd += ["--data-binary", "@" + data, "-H", "Content-Type: " + ctype]
        if out:
            cmd += ["-o", out]
        cmd.append("http://127.0.0.1:%d%s" % (self.port, path))
        r = subprocess.run(cmd, capture_output=True, check=True)
        return None if out else json.loads(r.stdout)

    def upload(self, scene):
        glb = open(scene, "rb").read(4) == b"glTF"
        return self.curl("/v1/scenes", data=scene,
                         ctype="model/gltf-binary" if glb else "model/gltf+json")["id"]

    def render(self, sid, camera, settings, bounces, out):
        s = dict(settings)
        s["bounces"] = bounces
        body = os.path.join(self.dir, "job.json")
        json.dump({"scene": sid, "camera": camera, "width": self.a.size, "height": self.a.size,
                   "settings": s, "outputs": ["exr"]}, open(body, "w"))
        job = self.curl("/v1/jobs", data=body, ctype="application/json")
        while job["state"] not in ("completed", "failed", "canceled"):
            time.sleep(0.1)
            job = self.curl("/v1/jobs/" + job["id"])
        if job["state"] != "completed":
            raise RuntimeError("pbgid job %s: %s" % (job["state"], job.get("error")))
        if out:
            self.curl("/v1/jobs/%s/output.exr" % job["id"], out=out)
        return job

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.logf.close()
        shutil.rmtree(self.dir, ignore_errors=True)


def pbgi_warm(a, daemon, scene, bounces, settings, exr):
    """Primes the daemon's cloud cache with a look_at camera, then times camera 0 jobs."""
    sid = daemon.upload(scene)
    centre, size = scene_centre(scene)
    prime = {"position": centre, "look_at": [centre[0] + size[0], centre[1], centre[2]],
             "up": [0, 1, 0], "yfov_deg": 50}
    daemon.render(sid, prime, settings, bounces, None)

    def once(i):
        c0 = daemon.cpu()
        job = daemon.render(sid, 0, settings, bounces, None)
        c1 = daemon.cpu()
        if job.get("cache", {}).get("point_cloud") not in ("hit", "not_needed"):
            raise RuntimeError("warm job missed the cloud cache: %s" % job.get("cache"))
        return c1 - c0, job

    med, cpus, job = repeat(a, once)
    daemon.curl("/v1/jobs/%s/output.exr" % job["id"], out=exr)
    return med, cpus, job


# ------------------------------------------------------------------------------------------
# the run


def pick(cands):
    """The interpolated candidates if any (an extrapolated curve may flatter either side), else
    all of them."""
    inside = [c for c in cands if not c[1]]
    return inside or cands


def bench_scene(a, name, bounces, daemon):
    scene = scene_file(a, name)
    ref = cycles_ref = reference(a, name, scene, bounces)
    if name in a.pt_ref:
        ref = pt_reference(a, name, scene, bounces)
    if a.refs_only:
        return None
    log("%s, bounces %d (reference %s)" % (name, bounces, os.path.basename(ref)))
    cyc = cycles_points(a, name, scene, bounces, cycles_ref)
    if a.cycles_only:
        return None
    ladder = [p for p in cyc if p["curve"] == "spp"]
    adaptive = [p for p in cyc if p["curve"] == "adaptive"]
    d = os.path.join(a.work, "%s_b%d" % (name, bounces))
    os.makedirs(d, exist_ok=True)
    rows = []
    for label, settings in a.presets:
        exr, stats = os.path.join(d, label + ".exr"), os.path.join(d, label + ".json")
        cold, cold_runs, st = pbgi_cold(a, scene, bounces, settings, exr, stats)
        m = compare(a, exr, ref)
        row = {"renderer": "pbgi", "curve": "preset", "label": label,
               "binary": "%s (sha256 %s)" % (os.path.relpath(a.pbgi, ROOT), sha12(a.pbgi)),
               "measured": datetime.datetime.utcnow().isoformat(timespec="seconds") + "Z",
               "settings": " ".join("%s=%s" % kv for kv in settings.items()),
               "cpu_s": cold, "cpu_runs": cold_runs,
               "cpu_render_s": st["cpu_ms"]["render"] / 1000.0,
               "cpu_process_s": st["cpu_ms"]["process"] / 1000.0,
               "wall_s": st["timings_ms"].get("wall", 0) / 1000.0,
               "peak_mib": st.get("peak_memory_bytes", 0) / 2**20,
               "surfels": st.get("counts", {}).get("surfels"),
               "reference": os.path.basename(ref)}
        row.update(metrics_row(m))
        if daemon is not None:
            wexr = os.path.join(d, label + "_warm.exr")
            warm, warm_runs, job = pbgi_warm(a, daemon, scene, bounces, settings, wexr)
            wm = compare(a, wexr, ref)
            row.update({"warm_cpu_s": warm, "warm_runs": warm_runs,
                        "warm_rel_mse": wm["rel_mse"],
                        "warm_job_gather_ms": job["timings_ms"].get("gather"),
                        "warm_job_total_ms": job["timings_ms"].get("total")})
        add_ratios(row, ladder, adaptive)
        log("  pbgi   %-9s cold %6.2f s warm %s relMSE %.3e  cycles@equal %s  cold x%s warm x%s" % (
            label, cold, "%6.2f s" % row["warm_cpu_s"] if "warm_cpu_s" in row else "-",
            row["rel_mse"], "%.2f s" % row["cycles_equal_s"] if row.get("cycles_equal_s") else "-",
            "%.2f" % row["cold_ratio"] if row.get("cold_ratio") else "-",
            "%.2f" % row["warm_ratio"] if row.get("warm_ratio") else "-"))
        rows.append(row)
    write_csv(a, name, bounces, rows + cyc)
    return {"scene": name, "bounces": bounces, "rows": rows, "cycles": cyc}


CSV_FIELDS = ["renderer", "curve", "label", "settings", "spp", "threshold", "cpu_s", "cpu_runs",
              "warm_cpu_s", "warm_runs", "rel_mse", "warm_rel_mse", "block_8", "block_16",
              "fireflies", "mean_abs_rel_error", "rmse", "cycles_spp_s",
              "cycles_spp_extrapolated", "cycles_adaptive_s", "cycles_adaptive_extrapolated",
              "cycles_equal_s", "cycles_equal_curve", "cycles_equal_extrapolated", "cold_ratio",
              "warm_ratio", "warm_extrapolated", "cpu_render_s", "cpu_process_s", "wall_s",
              "peak_mib", "surfels", "warm_job_gather_ms", "warm_job_total_ms", "reference",
              "measured", "binary"]


def write_csv(a, name, bounces, rows):
    path = os.path.join(a.results, "suite_%s_b%d.csv" % (name, bounces))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (json.dumps(v) if isinstance(v, list) else v) for k, v in r.items()})


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def fnum(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def block_summary(v, key):
    """A block metric cell: a number, or the worst value of a JSON object."""
    if v in (None, ""):
        return "-"
    try:
        x = json.loads(v)
    except (TypeError, ValueError):
        return v
    if isinstance(x, dict):
        for k in ("worst", "max", "rel_mse_max", "count", "value"):
            if k in x:
                return "%.3g" % x[k] if isinstance(x[k], (int, float)) else str(x[k])
        return json.dumps(x)
    return "%.3g" % x if isinstance(x, (int, float)) else str(x)


def recompute(path):
    """Re-derives a CSV's ratios from its own Cycles rows (the interpolation may change)."""
    rows = read_csv(path)
    cyc = [r for r in rows if r["renderer"] == "cycles"]
    ladder = [r for r in cyc if r["curve"] == "spp"]
    adaptive = [r for r in cyc if r["curve"] == "adaptive"]
    for r in rows:
        if r["renderer"] == "pbgi":
            add_ratios(r, ladder, adaptive)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def write_md(a):
    """bench/results/suite.md from every suite_*_b*.csv (so a partial rerun keeps the rest)."""
    files = sorted(f for f in os.listdir(a.results) if re.match(r"suite_.*_b\d+\.csv$", f))
    for f in files:
        recompute(os.path.join(a.results, f))
    order = {s: i for i, s in enumerate(SCENES + ["large"])}

    def key(f):
        m = re.match(r"suite_(.*)_b(\d+)\.csv$", f)
        return order.get(m.group(1), 99), m.group(1), int(m.group(2))

    binaries = sorted({r.get("binary") or "?" for f in files
                       for r in read_csv(os.path.join(a.results, f)) if r["renderer"] == "pbgi"})
    lines = ["# The bench suite: pbgi against Blender Cycles at equal error", "",
             "Written by `bench/suite/run.sh` (%s, pbgi %s). %dx%d, one thread per timed render; "
             "errors against a Cycles reference (%d spp); CPU seconds (medians). cold = the whole "
             "`pbgi render` process (user + sys); warm = pbgid's CPU for a job rendering the "
             "scene's camera after another camera's job baked the cloud (Step II + encode). "
             "\"Cycles at equal error\" = Cycles' one-thread CPU time (render call) log-log "
             "interpolated at pbgi's relMSE on the faster of its fixed-spp and adaptive curves "
             "(a curve that brackets pbgi's error is preferred; * = extrapolated past both "
             "curves' ends). Ratio > 1: pbgi is faster." % (
                 datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"),
                 ", ".join(binaries), a.size, a.size, a.ref_spp), "",
             "| scene | bounces | preset | cold CPU s | warm CPU s | relMSE | Cycles at equal "
             "error s | cold ratio | warm ratio | worst 8x8 block | fireflies |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    order_notes = []
    for f in sorted(files, key=key):
        _, scene, bounces = key(f)
        rows = read_csv(os.path.join(a.results, f))
        pb = [r for r in rows if r["renderer"] == "pbgi"]
        for r in pb:
            ex = "*" if r.get("cycles_equal_extrapolated") == "True" else ""
            wx = "*" if r.get("warm_extrapolated") == "True" else ""
            cold, warm = fnum(r["cpu_s"]), fnum(r.get("warm_cpu_s"))
            ce = fnum(r.get("cycles_equal_s"))
            lines.append("| %s | %d | %s | %s | %s | %.2e | %s | %s | %s | %s | %s |" % (
                scene, bounces, r["label"], "%.2f" % cold,
                "%.2f" % warm if warm is not None else "-", fnum(r["rel_mse"]),
                "%.2f%s" % (ce, ex) if ce is not None else "-",
                "%.2f%s" % (fnum(r["cold_ratio"]), ex) if fnum(r.get("cold_ratio")) else "-",
                "%.2f%s" % (fnum(r["warm_ratio"]), wx) if fnum(r.get("warm_ratio")) else "-",
                block_summary(r.get("block_8"), "block_8"),
                block_summary(r.get("fireflies"), "fireflies")))
        by = {r["label"]: r for r in pb}
        seq = [by[k] for k in ("draft", "preview", "final") if k in by]
        if len(seq) == 3:
            errs = [fnum(r["rel_mse"]) for r in seq]
            cold = [fnum(r["cpu_s"]) for r in seq]
            ok_e = errs[0] > errs[1] > errs[2]
            ok_t = cold[0] < cold[1] < cold[2]
            order_notes.append("| %s | %d | %s | %s | %s |" % (
                scene, bounces, " > ".join("%.2e" % e for e in errs),
                " < ".join("%.2f" % t for t in cold),
                "yes" if ok_e and ok_t else "**no** (%s)" % ", ".join(
                    w for w, ok in (("error", ok_e), ("time", ok_t)) if not ok)))
    lines += ["", "## Are the presets ordered? (draft, preview, final: error falling, cold time "
              "rising)", "", "| scene | bounces | relMSE | cold CPU s | ordered |",
              "| --- | --- | --- | --- | --- |"] + order_notes
    lines += ["", "## Cycles' curves", "",
              "Each relMSE is against the reference, so it includes the reference's own noise; "
              "the last column bounds that noise by the ladder's top point scaled as 1/spp to the "
              "reference's spp (an upper bound: Cycles' sampling converges faster than 1/spp).",
              "", "| scene | bounces | curve | CPU s | relMSE | reference noise <= |",
              "| --- | --- | --- | --- | --- | --- |"]
    for f in sorted(files, key=key):
        _, scene, bounces = key(f)
        cyc = [r for r in read_csv(os.path.join(a.results, f)) if r["renderer"] == "cycles"]
        top = max((r for r in cyc if r["curve"] == "spp"), key=lambda r: fnum(r["spp"]),
                  default=None)
        for r in cyc:
            noise = "%.1e" % (fnum(top["rel_mse"]) * fnum(top["spp"]) / a.ref_spp) \
                if r is top else ""
            lines.append("| %s | %d | %s | %.2f | %.2e | %s |" % (
                scene, bounces, r["label"], fnum(r["cpu_s"]), fnum(r["rel_mse"]), noise))
    with open(os.path.join(a.results, "suite.md"), "w") as out:
        out.write("\n".join(lines) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--large", action="store_true")
    ap.add_argument("--bounces", default="1,4")
    ap.add_argument("--presets", default="draft,preview,final,defaults")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--ref-threads", type=int, default=2)
    ap.add_argument("--pt-ref", default="", help="scenes judged against pbgi's path tracer")
    ap.add_argument("--pt-ref-seeds", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--build", default="build")
    ap.add_argument("--pbgi")
    ap.add_argument("--pbgid")
    ap.add_argument("--compare", help="the pbgi whose `compare` measures errors (default --pbgi)")
    ap.add_argument("--no-warm", action="store_true")
    ap.add_argument("--refs-only", action="store_true")
    ap.add_argument("--fresh-cycles", action="store_true")
    ap.add_argument("--cycles-only", action="store_true")
    ap.add_argument("--nice", type=int, default=10)
    ap.add_argument("--results", default=os.path.join(ROOT, "bench", "results"))
    ap.add_argument("--md-only", action="store_true")
    a = ap.parse_args()
    build = os.path.join(ROOT, a.build) if not os.path.isabs(a.build) else a.build
    a.pbgi = os.path.abspath(a.pbgi or os.path.join(build, "client", "pbgi"))
    a.pbgid = os.path.abspath(a.pbgid or os.path.join(build, "server", "pbgid"))
    a.compare = os.path.abspath(a.compare or a.pbgi)
    a.work = os.path.join(ROOT, "build", "bench", "suite")
    a.cache = os.path.join(ROOT, "build", "bench", "cache")
    os.makedirs(a.work, exist_ok=True)
    os.makedirs(a.cache, exist_ok=True)
    os.makedirs(a.results, exist_ok=True)
    a.ladder, a.adaptive = LADDER, ADAPTIVE
    if a.quick:
        a.ladder, a.adaptive, a.repeats = [16, 64, 256], [0.03, 0.01], 1
    names = [s for s in a.scenes.split(",") if s] + (["large"] if a.large else [])
    wanted = a.presets.split(",")
    a.presets = [p for p in PRESETS if p[0] in wanted]
    a.pt_ref = [s for s in a.pt_ref.split(",") if s]
    if a.md_only:
        write_md(a)
        return
    for exe in (a.pbgi,) + (() if a.no_warm or a.refs_only else (a.pbgid,)):
        if not os.access(exe, os.X_OK):
            raise SystemExit("no %s: build it first (or --build DIR / --pbgi / --pbgid)" % exe)
    daemon = None if a.no_warm or a.refs_only or a.cycles_only else Daemon(a)
    try:
        for name in names:
            for b in [int(x) for x in a.bounces.split(",")]:
                bench_scene(a, name, b, daemon)
                if not (a.refs_only or a.cycles_only):
                    write_md(a)
    finally:
        if daemon is not None:
            daemon.stop()


if __name__ == "__main__":
    main()
