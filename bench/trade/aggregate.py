#!/usr/bin/env python3
"""Aggregates a bench/trade run: one CSV row per point (settings, median time per phase, peak
memory, every compare metric), an SVG of relMSE against time (log-log: PBGI points, their Pareto
front, the path tracer's spp curve, presets marked) and a Markdown table of the Pareto points with
the speed ratio at equal error. Python 3 standard library only.

Time is the render call's CPU time (user + system, all threads; the median of the repeats): on
shared, loaded cores it counts a render's work, where wall time also counts waiting for a core.
Each phase's wall time (median) is in the CSV too. The ratio at equal error: the path tracer's
(time, relMSE) points are joined in log-log space and read at each PBGI Pareto point's relMSE;
outside the ladder's range the nearest segment's line is extended (marked "extrapolated"). Reported as t_PT / t_PBGI: above 1 PBGI is faster.

Usage: aggregate.py MANIFEST --csv OUT.csv --svg OUT.svg --md OUT.md [--title TEXT]
"""
import argparse
import csv
import json
import math
import statistics


def load(manifest):
    points = []
    with open(manifest) as f:
        for line in f:
            kind, label, settings, stats_files, compare_file = line.rstrip("\n").split("\t")
            runs = [json.load(open(p)) for p in stats_files.split(",")]
            metrics = json.load(open(compare_file))
            phases = sorted({k for r in runs for k in r["timings_ms"]})
            timings = {k: statistics.median(r["timings_ms"].get(k, 0.0) for r in runs)
                       for k in phases}
            cpu = [r["cpu_ms"]["render"] for r in runs]
            points.append({
                "kind": kind, "label": label, "settings": settings, "runs": len(runs),
                "time_s": statistics.median(cpu) / 1000.0, "timings_ms": timings,
                "wall_s": timings["total"] / 1000.0,
                "time_spread": (max(cpu) - min(cpu)) / 1000.0,
                "peak_mib": max(r["peak_memory_bytes"] for r in runs) / 2**20,
                "counts": runs[0]["counts"], "threads": runs[0]["threads"],
                "metrics": metrics,
                "rel_mse": metrics["rel_mse"],
            })
    return points


def pareto(points):
    """Points no other point beats in both time and error, sorted by time."""
    front, best = [], math.inf
    for p in sorted(points, key=lambda p: (p["time_s"], p["rel_mse"])):
        if p["rel_mse"] < best:
            front.append(p)
            best = p["rel_mse"]
    return front


def pt_time_at(pt, err):
    """Path-tracer time at relMSE `err`, log-log interpolated; (time, extrapolated)."""
    curve = sorted(((math.log(p["rel_mse"]), math.log(p["time_s"])) for p in pt), reverse=True)
    le = math.log(err)
    if len(curve) < 2:
        return math.exp(curve[0][1]), True
    extrapolated = le > curve[0][0] or le < curve[-1][0]
    # Segment: the one containing le, else the nearest end segment.
    seg = 0
    for i in range(len(curve) - 1):
        if curve[i][0] >= le >= curve[i + 1][0]:
            seg = i
            break
    else:
        seg = 0 if le > curve[0][0] else len(curve) - 2
    (e0, t0), (e1, t1) = curve[seg], curve[seg + 1]
    if e0 == e1:
        return math.exp(t0), extrapolated
    return math.exp(t0 + (le - e0) * (t1 - t0) / (e1 - e0)), extrapolated


def write_csv(points, path):
    phase_keys = sorted({k for p in points for k in p["timings_ms"]})
    metric_keys = ["rel_mse", "rmse", "mean_abs_rel_error", "max_abs_error", "mean_image",
                   "mean_reference"]
    count_keys = ["surfels", "octree_nodes", "nodes_with_sh", "octree_bytes", "cloud_bytes",
                  "camera_gathers", "samples_gathered_directly", "mean_nodes_visited", "mean_clusters_splatted",
                  "pt_rays"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["kind", "label", "settings", "threads", "runs", "cpu_s", "cpu_spread_s", "wall_s",
                    "peak_mib"] + ["ms_" + k for k in phase_keys] + metric_keys + count_keys)
        for p in points:
            w.writerow([p["kind"], p["label"], p["settings"], p["threads"], p["runs"],
                        "%.4f" % p["time_s"], "%.4f" % p["time_spread"],
                        "%.4f" % p["wall_s"], "%.1f" % p["peak_mib"]] +
                       ["%.2f" % p["timings_ms"][k] if k in p["timings_ms"] else ""
                        for k in phase_keys] +
                       ["%.6g" % p["metrics"][k] for k in metric_keys] +
                       ["%.6g" % p["counts"][k] if k in p["counts"] else "" for k in count_keys])


def write_svg(pbgi, front, pt, path, title):
    W, H = 760, 520
    left, right, top, bottom = 80, 210, 40, 60
    everything = pbgi + pt
    tmin = min(p["time_s"] for p in everything)
    tmax = max(p["time_s"] for p in everything)
    emin = min(p["rel_mse"] for p in everything)
    emax = max(p["rel_mse"] for p in everything)
    x0, x1 = math.floor(math.log10(tmin) * 2) / 2, math.ceil(math.log10(tmax) * 2) / 2
    y0, y1 = math.floor(math.log10(emin) * 2) / 2, math.ceil(math.log10(emax) * 2) / 2

    def sx(t):
        return left + (math.log10(t) - x0) / (x1 - x0) * (W - left - right)

    def sy(e):
        return top + (y1 - math.log10(e)) / (y1 - y0) * (H - top - bottom)

    out = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" '
           'viewBox="0 0 %d %d" font-family="sans-serif" font-size="11">' % (W, H, W, H),
           '<rect width="100%" height="100%" fill="white"/>',
           '<text x="%d" y="22" font-size="13">%s</text>' % (left, escape(title))]
    # Grid and ticks at decades (and labelled halves where the range is narrow).
    for k in range(math.floor(x0), math.ceil(x1) + 1):
        for m in (1, 2, 5):
            v = math.log10(m) + k
            if x0 <= v <= x1:
                X = sx(10 ** v)
                out.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#%s"/>' %
                           (X, top, X, H - bottom, "ccc" if m == 1 else "eee"))
                out.append('<text x="%.1f" y="%d" text-anchor="middle">%s</text>' %
                           (X, H - bottom + 15, fmt_num(10 ** v)))
    for k in range(math.floor(y0), math.ceil(y1) + 1):
        for m in (1, 2, 5):
            v = math.log10(m) + k
            if y0 <= v <= y1:
                Y = sy(10 ** v)
                out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#%s"/>' %
                           (left, Y, W - right, Y, "ccc" if m == 1 else "eee"))
                out.append('<text x="%d" y="%.1f" text-anchor="end">%s</text>' %
                           (left - 5, Y + 4, "%.0e" % 10 ** v if m == 1 else ""))
    out.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="black"/>' %
               (left, top, W - left - right, H - top - bottom))
    out.append('<text x="%d" y="%d" text-anchor="middle">render CPU time (s, log)</text>' %
               ((left + W - right) / 2, H - 20))
    out.append('<text transform="translate(20,%d) rotate(-90)" text-anchor="middle">'
               'relative MSE vs reference (log)</text>' % ((top + H - bottom) / 2))

    def polyline(pts, colour, dash=""):
        d = " ".join("%.1f,%.1f" % (sx(p["time_s"]), sy(p["rel_mse"])) for p in pts)
        out.append('<polyline points="%s" fill="none" stroke="%s" stroke-width="1.6" %s/>' %
                   (d, colour, 'stroke-dasharray="%s"' % dash if dash else ""))

    ptc, front_c = "#c0392b", "#1f5fa8"
    polyline(sorted(pt, key=lambda p: p["time_s"]), ptc)
    for p in pt:
        X, Y = sx(p["time_s"]), sy(p["rel_mse"])
        out.append('<rect x="%.1f" y="%.1f" width="6" height="6" fill="%s"/>' % (X - 3, Y - 3, ptc))
        out.append('<text x="%.1f" y="%.1f" fill="%s">%s</text>' %
                   (X + 5, Y - 5, ptc, p["label"].replace("pt spp=", "")))
    polyline(front, front_c, "5,3")
    for p in pbgi:
        X, Y = sx(p["time_s"]), sy(p["rel_mse"])
        on_front = p in front
        if p["label"].startswith("preset="):
            out.append('<path d="M%.1f %.1f l5 5 l-5 5 l-5 -5 z" fill="#e67e22" stroke="black" '
                       'stroke-width="0.6"/>' % (X, Y - 5))
            out.append('<text x="%.1f" y="%.1f">%s</text>' % (X + 7, Y + 4,
                                                              p["label"].replace("preset=", "")))
        else:
            out.append('<circle cx="%.1f" cy="%.1f" r="3.2" fill="%s" stroke="black" '
                       'stroke-width="0.5"><title>%s</title></circle>' %
                       (X, Y, front_c if on_front else "#bbb", escape(p["label"])))
    # Legend.
    lx, ly = W - right + 15, top + 10
    items = [("rect", ptc, "path tracer (spp)"), ("line", front_c, "PBGI Pareto front"),
             ("circle", front_c, "PBGI, on the front"), ("circle", "#bbb", "PBGI, other settings"),
             ("diamond", "#e67e22", "PBGI presets")]
    for i, (shape, colour, text) in enumerate(items):
        Y = ly + i * 18
        if shape == "rect":
            out.append('<rect x="%d" y="%d" width="6" height="6" fill="%s"/>' % (lx, Y - 3, colour))
        elif shape == "line":
            out.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="%s" stroke-width="1.6" '
                       'stroke-dasharray="5,3"/>' % (lx - 4, Y, lx + 10, Y, colour))
        elif shape == "circle":
            out.append('<circle cx="%d" cy="%d" r="3.2" fill="%s" stroke="black" '
                       'stroke-width="0.5"/>' % (lx + 3, Y, colour))
        else:
            out.append('<path d="M%d %d l5 5 l-5 5 l-5 -5 z" fill="%s" stroke="black" '
                       'stroke-width="0.6"/>' % (lx + 3, Y - 5, colour))
        out.append('<text x="%d" y="%d">%s</text>' % (lx + 16, Y + 4, text))
    # Front labels (short) beside the legend.
    Y = ly + len(items) * 18 + 14
    out.append('<text x="%d" y="%d" font-weight="bold">front, left to right</text>' % (lx - 4, Y))
    for i, p in enumerate(front):
        out.append('<text x="%d" y="%d" font-size="9">%d. %s</text>' %
                   (lx - 4, Y + 14 + i * 12, i + 1, escape(p["label"][:34])))
    for i, p in enumerate(front):
        out.append('<text x="%.1f" y="%.1f" font-size="9" fill="%s">%d</text>' %
                   (sx(p["time_s"]) - 3, sy(p["rel_mse"]) + 13, front_c, i + 1))
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def escape(s):
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def fmt_num(v):
    return ("%g" % v) if v >= 0.01 else "%.0e" % v


def write_md(front, pt, ratios, path, title):
    lines = ["Pareto front of PBGI (%s):" % title, "",
             "| PBGI settings | CPU time | relMSE | path tracer time at that relMSE | t_PT / t_PBGI |",
             "| --- | --- | --- | --- | --- |"]
    for p, (t_pt, extra) in zip(front, ratios):
        lines.append("| `%s` | %.2f s | %.2e | %.2f s%s | %.2f |" %
                     (p["label"], p["time_s"], p["rel_mse"], t_pt,
                      " (extrapolated)" if extra else "", t_pt / p["time_s"]))
    lines += ["", "| path tracer | CPU time | relMSE |", "| --- | --- | --- |"]
    for p in sorted(pt, key=lambda p: p["time_s"]):
        lines.append("| %s | %.2f s | %.2e |" % (p["label"].replace("pt ", ""), p["time_s"],
                                                  p["rel_mse"]))
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("manifest")
    ap.add_argument("--csv", required=True)
    ap.add_argument("--svg", required=True)
    ap.add_argument("--md", required=True)
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    points = load(a.manifest)
    pbgi = [p for p in points if p["kind"] == "pbgi"]
    pt = [p for p in points if p["kind"] == "pathtrace"]
    front = pareto(pbgi)
    ratios = [pt_time_at(pt, p["rel_mse"]) for p in front]
    write_csv(points, a.csv)
    write_svg(pbgi, front, pt, a.svg, a.title)
    for line in write_md(front, pt, ratios, a.md, a.title):
        print(line)
    best = max((t_pt / p["time_s"], p["label"]) for p, (t_pt, _) in zip(front, ratios))
    print("\nbest speed ratio at equal error (t_PT / t_PBGI): %.2f (%s); goal >= 10" % best)


if __name__ == "__main__":
    main()
