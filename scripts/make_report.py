#!/usr/bin/python3
"""Builds DIR/report.html from the files `pmcsim reproduce` wrote: self-contained (every figure
embedded as base64 PNG), opens offline, lays the figures out as the paper does and puts the
measured numbers beside the paper's (docs/paper/*.csv, kept in the project).

usage: make_report.py DIR [--paper-dir docs/paper]
"""
import argparse
import base64
import csv
import html
import os
import sys


def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(ln for ln in f if not ln.startswith("#")))


def with_floor(rows):
    """The noise floor's mean ± SD as one cell each, beside the NRMSE and SSIM columns."""
    out = []
    for r in rows:
        r = dict(r)
        for what, mean, sd in (("NRMSE", "nrmse_noise_floor", "nrmse_noise_floor_sd"),
                               ("SSIM", "ssim_noise_floor", "ssim_noise_floor_sd")):
            try:
                r["noise floor " + what] = f"{float(r[mean]):.4f} ± {float(r[sd]):.4f}"
            except (KeyError, TypeError, ValueError):
                r["noise floor " + what] = ""
        out.append(r)
    return out


def img(path, width=None):
    with open(path, "rb") as f:
        b64 = base64.b64encode(f.read()).decode()
    w = f' style="max-width:{width}"' if width else ""
    name = html.escape(os.path.basename(path))
    return f'<figure><img alt="{name}" data-file="{name}" src="data:image/png;base64,{b64}"{w}><figcaption>{name}</figcaption></figure>'


# Provenance of every CSV column (DIR/provenance.csv, written by pmcsim from
# cli/experiments/provenance.cpp): file -> column -> (provenance, source).
PROVENANCE = {}
# Report columns derived from a CSV column: their provenance is that column's.
DERIVED = {"noise floor NRMSE": "nrmse_noise_floor", "noise floor SSIM": "ssim_noise_floor"}
PAPER_COLUMNS = ("paper_reg_angle_deg", "paper_sensor_angle_deg")


def load_provenance(d):
    for r in read_csv(os.path.join(d, "provenance.csv")):
        PROVENANCE.setdefault(r["file"], {})[r["column"]] = (r["provenance"], r["source"])


def header(c, src):
    """A column header with its provenance under it (and its source as the tooltip)."""
    if c in PAPER_COLUMNS:
        prov, source = "paper", "the paper's Table I (docs/paper/table1.csv)"
    else:
        prov, source = PROVENANCE.get(src, {}).get(DERIVED.get(c, c), ("", ""))
    tag = f"<br><small class='prov-{prov}'>{html.escape(prov)}</small>" if prov else ""
    return f"<th title=\"{html.escape(source)}\" data-provenance=\"{html.escape(prov)}\">{html.escape(c)}{tag}</th>"


def table(rows, cols, fmt=None, src=None):
    if not rows:
        return "<p><em>not produced</em></p>"
    out = ["<table><tr>" + "".join(header(c, src) for c in cols) + "</tr>"]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            try:
                v = (fmt or "{:.3f}").format(float(v)) if v not in ("", None) and not v.isdigit() else v
            except ValueError:
                pass
            cells.append(f"<td>{html.escape(str(v))}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out + ["</table>"])


def figures_matching(figdir, prefix):
    if not os.path.isdir(figdir):
        return []
    return [os.path.join(figdir, f) for f in sorted(os.listdir(figdir)) if f.startswith(prefix) and f.endswith(".png")]


# The loop measured with real processes (cli/experiments/loop_measure.cpp): key, quantity, how.
LOOP_ROWS = [
    ("loop_packets_per_s", "packets per second ingested by the tracker", "tracker stats (packets_good) over the real-time TR loop"),
    ("loop_query_p50_us", "query round trip p50 (µs)", "back-to-back queries over TCP loopback"),
    ("loop_query_p99_us", "query round trip p99 (µs)", "same burst"),
    ("loop_query_p999_us", "query round trip p99.9 (µs)", "same burst"),
    ("loop_realtime_trs", "TRs of the real-time loop", "one query per TR on the wall-clock grid"),
    ("loop_realtime_misses", "misses (reply not back by the next update)", "real-time TR loop"),
    ("loop_realtime_age_p50_ms", "estimate age p50 (ms, tracker receipt to update)", "real-time TR loop"),
    ("loop_realtime_age_max_ms", "estimate age max (ms)", "real-time TR loop"),
]


def loop_block(summary):
    out = ["<h2>The loop measured (real processes)</h2>",
           f"<p>{html.escape(summary.get('loop_setup', 'not run (only reproduce all measures the loop)'))}. "
           "Measured in this run on this host, beside the model's values above; the virtual clock never uses them.</p>",
           "<table><tr><th>quantity</th><th>measured</th><th>how</th><th>model (virtual clock)</th></tr>"]
    model = {k: f"{m} = {summary[m]}" for k, m in (("loop_packets_per_s", "packet_rate_hz"),
                                                   ("loop_query_p50_us", "query_reply_ms"),
                                                   ("loop_realtime_misses", "missed_updates"))
             if m in summary}
    for key, meaning, how in LOOP_ROWS:
        out.append(f"<tr><td>{html.escape(meaning)}</td><td data-key=\"{key}\">{html.escape(summary.get(key, 'n/a'))}</td>"
                   f"<td>{html.escape(how)}</td><td>{html.escape(model.get(key, ''))}</td></tr>")
    out.append("</table>")
    return "\n".join(out)


def _num(r, key):
    try:
        return float(r[key])
    except (KeyError, TypeError, ValueError):
        return None


def compliance_fit(sweep, paper_t1, tests=("0", "1", "2")):
    """The compliance fraction that reproduces the paper's sensor − registration gaps of TESTS in
    this run's sweep: per test, sensor − truth is a line in the fraction (least squares over the
    sweep's scales); the fraction minimises the squared gap to the paper's sensor − registration
    over the tests (registration ≈ truth: docs/reproduce.md). None when the sweep lacks a test."""
    num = den = 0.0
    for t in tests:
        pts = [(_num(r, "compliance_fraction"), _num(r, "angle_err_deg")) for r in sweep if r.get("test") == t]
        pts = [(f, e) for f, e in pts if f is not None and e is not None]
        pr = paper_t1.get(t, {})
        gap = None if not pr else _num(pr, "sensor_angle_deg") - _num(pr, "reg_angle_deg")
        if len(pts) < 2 or gap is None:
            return None
        mf = sum(f for f, _ in pts) / len(pts)
        me = sum(e for _, e in pts) / len(pts)
        sxx = sum((f - mf) ** 2 for f, _ in pts)
        if sxx == 0:
            return None
        b = sum((f - mf) * (e - me) for f, e in pts) / sxx
        a = me - b * mf
        num += b * (gap - a)
        den += b * b
    return num / den if den else None


def compliance_block(sweep, paper_t1):
    """The compliance sweep (compliance_sweep.csv): sensor − truth per test at each scale of the
    fitted compliance fraction, how the fraction was fitted, and what follows from it."""
    out = ["<h2>Compliance sweep — the fitted device parameter</h2>"]
    if not sweep:
        return "\n".join(out + ["<p><em>not produced</em></p>"])
    gaps = []
    for t in ("0", "1", "2"):
        pr = paper_t1.get(t)
        if pr:
            reg, sen = _num(pr, "reg_angle_deg"), _num(pr, "sensor_angle_deg")
            gaps.append(f"test {t}: {sen - reg:+.2f}° of {reg:.2f}° ({100 * (sen - reg) / reg:+.1f} %)")
    default = [r for r in sweep if r.get("scale") == "x1"]
    f_default = _num(default[0], "compliance_fraction") if default else None
    fit = compliance_fit(sweep, paper_t1)
    text = ("<p>The mount compliance fraction (the device turns this fraction less than the object, "
            "<code>Mechanics::compliance_fraction</code>) is not measured: it is <strong>fitted to Table I</strong>. "
            "The paper's sensor − registration gaps of its large rotations, "
            + html.escape("; ".join(gaps)) +
            ", are the 1–3 % range the default "
            + (f"{100 * f_default:.1f} %" if f_default is not None else "fraction") +
            " was chosen from (the hand-held tests' large rotations; compliance scales with the angle). "
            "The wobbler tests 3 and 4 are not used: their gaps (5–6 % of the angle in the paper) would ask "
            "for a larger fraction.")
    if fit is not None:
        text += (f" Fitted again on this run's sweep (sensor − truth of tests 0–2 linear in the fraction, "
                 f"least squares against the paper's gaps): {100 * fit:.2f} %.")
    text += (" The outcome \"sensor smaller than registration\" therefore follows from this fit; it is not an "
             "independent result. The sweep below reruns the ablation's TR loops with every imperfection on "
             "and the fraction at 0, ½, 1 and 2 times its default.</p>")
    out.append(text)
    tests = sorted({r["test"] for r in sweep}, key=int)
    rows = []
    for scale in dict.fromkeys(r["scale"] for r in sweep):
        rs = {r["test"]: r for r in sweep if r["scale"] == scale}
        f = _num(next(iter(rs.values())), "compliance_fraction")
        row = {"scale": scale, "compliance fraction": "" if f is None else f"{100 * f:.2f} %"}
        smaller = 0
        for t in tests:
            e = _num(rs.get(t, {}), "angle_err_deg")
            row[f"test {t} sensor − truth °"] = "" if e is None else f"{e:+.3f}"
            smaller += 1 if e is not None and e < 0 else 0
        row["tests with sensor < truth"] = f"{smaller} of {len(tests)}"
        rows.append(row)
    out.append(table(rows, ["scale", "compliance fraction"] + [f"test {t} sensor − truth °" for t in tests]
                     + ["tests with sensor < truth"], fmt="{:+.3f}"))
    return "\n".join(out)


LEVELS = ["mild", "moderate", "strong", "severe"]


def claims_block(t1, fig9, sweep):
    """The paper's qualitative claims as they hold in this run's files, with the reason where one
    does not (docs/reproduce.md, "Results at full size")."""
    out = ["<h2>Claims as they hold in this run</h2><ul>"]
    if t1:
        not_smaller = [r for r in t1 if _num(r, "sensor_angle_deg") >= _num(r, "reg_angle_deg")]
        if not not_smaller:
            out.append(f"<li>Sensor angle smaller than the registration's in all {len(t1)} tests.</li>")
        else:
            why = []
            for r in not_smaller:
                t = r["test"]
                ang = _num(r, "true_angle_deg")
                x0 = [_num(s, "angle_err_deg") for s in sweep if s.get("scale") == "x0" and s.get("test") == t]
                x1 = [s for s in sweep if s.get("scale") == "x1" and s.get("test") == t]
                f = _num(x1[0], "compliance_fraction") if x1 else None
                w = f"test {t}: sensor {_num(r, 'sensor_angle_deg'):.2f}° vs registration {_num(r, 'reg_angle_deg'):.2f}°"
                if f is not None and ang is not None:
                    w += f"; the compliance share is {f:.3f} × {ang:.2f}° = {f * ang:.3f}°"
                    if x0 and x0[0] is not None:
                        w += f", while without compliance the sensor is already {x0[0]:+.3f}° from the truth"
                w += " (registration vs truth " + f"{_num(r, 'reg_angle_deg') - ang:+.3f}°)"
                why.append(w)
            out.append(f"<li><strong>Sensor angle not smaller than the registration's in {len(not_smaller)} of "
                       f"{len(t1)} tests</strong> (summary <code>sensor_smaller_all_tests</code> = no; the paper: "
                       "all smaller). " + html.escape("; ".join(why)) + ". There the compliance share is not larger than the "
                       "registration's own error and the sensor's deviation without compliance (noise and bias "
                       "terms), so compliance does not set the sign of sensor − registration.</li>")
    levels = {r["level"]: r for r in fig9}
    present = [lv for lv in LEVELS if lv in levels]
    if present:
        nrmse = [(lv, _num(levels[lv], "nrmse_corrected")) for lv in present]
        helped = [lv for lv in present
                  if _num(levels[lv], "nrmse_corrected") < _num(levels[lv], "nrmse_uncorrected")]
        failed = [lv for lv in present if lv not in helped]
        out.append(f"<li>Fig. 9: corrected NRMSE below uncorrected at {len(helped)} of {len(present)} levels "
                   f"({html.escape(', '.join(present))})"
                   + (f"; <strong>not at {html.escape(', '.join(failed))}</strong>" if failed else "") + ".</li>")
        inverted = [(a, b) for (a, x), (b, y) in zip(nrmse, nrmse[1:]) if x > y]
        if len(present) < 2:
            out.append("<li>Fig. 9's order over the levels: not shown (one level in this run).</li>")
        elif not inverted:
            out.append("<li>Fig. 9's corrected NRMSE grows with the level.</li>")
        else:
            pairs = "; ".join(f"{a} {dict(nrmse)[a]:.3f} > {b} {dict(nrmse)[b]:.3f}" for a, b in inverted)
            out.append("<li><strong>Fig. 9's corrected NRMSE is not monotone in the level</strong> (" + html.escape(pairs)
                       + "; the paper's levels grow monotonically). The levels are not one motion scaled: each "
                       "draws its own seeded motion, and strong and severe are simulated with coarser time nodes "
                       "(12° / 2° against 4° / 0.4°, their error budget); the corrected NRMSE follows the "
                       "rotation from the reference pose while the centre of k-space is acquired "
                       "(docs/reproduce.md, \"Results at full size\").</li>")
    out.append("</ul>")
    return "\n".join(out)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("dir")
    p.add_argument("--paper-dir", default=os.path.join(os.path.dirname(__file__), "..", "docs", "paper"))
    a = p.parse_args()
    d = a.dir
    figdir = os.path.join(d, "figures")
    paper_t1 = {r["test"]: r for r in read_csv(os.path.join(a.paper_dir, "table1.csv"))}
    numbers = read_csv(os.path.join(a.paper_dir, "numbers.csv"))
    summary_rows = read_csv(os.path.join(d, "summary.csv"))
    summary = {r["key"]: r["value"] for r in summary_rows}
    origin = {r["key"]: (r.get("provenance", ""), r.get("source", "")) for r in summary_rows}
    load_provenance(d)
    t1 = read_csv(os.path.join(d, "table1.csv"))
    for r in t1:
        pr = paper_t1.get(r["test"], {})
        r["paper_reg_angle_deg"] = pr.get("reg_angle_deg", "")
        r["paper_sensor_angle_deg"] = pr.get("sensor_angle_deg", "")
    used = set()
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>pmcsim — VectOrient reproduction</title>",
             "<style>body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
             "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:2px 6px;font-size:90%}"
             "figure{display:inline-block;margin:4px}img{max-width:100%}figcaption{font-size:75%;color:#555}</style>",
             "</head><body><h1>pmcsim — reproduction of VectOrient (IEEE TMI 2017)</h1>"]
    parts.append("<p>Every number in this report is <b>measured</b> (computed from this run's data), "
                 "<b>model</b> (a model input, a fitted parameter or the run's configuration) or "
                 "<b>paper</b> (quoted from the paper); each table marks it per column or per row, "
                 "and provenance.csv lists it for every column of every CSV file.</p>")
    parts.append("<h2>This run against the paper</h2><table><tr><th>quantity</th><th>paper</th><th>where</th>"
                 "<th>this run</th><th>provenance</th><th>source</th></tr>")
    for n in numbers:
        prov, source = origin.get(n["key"], ("", ""))
        parts.append(f"<tr><td>{html.escape(n['meaning'])}</td><td>{html.escape(n['paper_value'])}</td>"
                     f"<td>{html.escape(n['where'])}</td><td>{html.escape(summary.get(n['key'], 'n/a'))}</td>"
                     f"<td data-provenance=\"{html.escape(prov)}\">{html.escape(prov)}</td><td>{html.escape(source)}</td></tr>")
    parts.append("</table>")
    params = read_csv(os.path.join(d, "model_parameters.csv"))
    parts.append("<h2>Model parameters</h2><p>Every device, scanner and loop parameter that shapes a "
                 "headline number, as this run used it, with its origin.</p>")
    parts.append(table(params, ["parameter", "value", "unit", "provenance", "source"], fmt="{:g}",
                       src="model_parameters.csv"))
    parts.append(loop_block(summary))
    parts.append("<h2>Table I — change in orientation (scanner frame): registration, sensor, truth</h2>")
    parts.append(table(t1, src="table1.csv", cols=["test", "reg_angle_deg", "sensor_angle_deg", "true_angle_deg", "paper_reg_angle_deg",
                            "paper_sensor_angle_deg", "reg_axis_x", "reg_axis_y", "reg_axis_z", "sensor_axis_x",
                            "sensor_axis_y", "sensor_axis_z", "true_axis_x", "true_axis_y", "true_axis_z"]))
    fc = read_csv(os.path.join(d, "frame_calibration.csv"))
    parts.append("<h2>Frame calibration — Table I before and after X, leave-one-out</h2>")
    parts.append("<p>X is the rotation between the sensor's reference frame (its measured B0 and g) and the "
                 "gradient frame, A_reg = X·B_sensor·Xᵀ (hand–eye calibration, docs/frame-calibration.md). "
                 "Each test is judged by X fitted on the other tests (frame_pairs.csv holds the pairs; "
                 "<code>pmcsim calibrate-frame</code> fits them): residual |log(A_reg·(X·B_sensor·Xᵀ)ᵀ)| and the "
                 "axis gap before (X = I) and after. X conjugates the sensor's rotation, so it turns its axis "
                 "and cannot change its angle: the angle deficits of the mount's compliance (the device turns "
                 "1.5 % less than the object, docs/board.md) stay in every residual.</p>")
    parts.append(table(fc, src="frame_calibration.csv",
                       cols=["test", "fit_tests", "frame_angle_deg", "residual_before_deg", "residual_after_deg",
                             "angle_gap_deg", "axis_gap_before_deg", "axis_gap_after_deg", "fit_residual_rms_deg"]))
    parts.append("<h2>Fig. 8 — initial, corrected, final; |corrected (translation-registered) − initial|, "
                 "|final (rigidly registered) − initial|, scaled 0–25 % of the initial image</h2>")
    parts.append("<p>NRMSE and SSIM against the initial image over its noiseless object mask; the noise floor "
                 "is the same comparison between two initial scans that differ only in their noise "
                 "(mean ± SD over the noise draws).</p>")
    parts.append(table(with_floor(read_csv(os.path.join(d, "fig8_metrics.csv"))),
                       ["test", "nrmse_corrected", "nrmse_final", "noise floor NRMSE", "ssim_corrected",
                        "ssim_final", "noise floor SSIM"], src="fig8_metrics.csv"))
    for f in figures_matching(figdir, "fig8"):
        parts.append(img(f))
        used.add(f)
    parts.append("<h2>Fig. 9 — stationary, |stationary − corrected|, |stationary − uncorrected|</h2>")
    parts.append("<p>NRMSE and SSIM against the stationary image over its noiseless object mask; every scan "
                 "has its own noise, and the noise floor is the same comparison between two stationary "
                 "scans that differ only in their noise (mean ± SD over the noise draws).</p>")
    parts.append(table(with_floor(read_csv(os.path.join(d, "fig9_metrics.csv"))),
                       ["level", "nrmse_corrected", "nrmse_uncorrected", "noise floor NRMSE", "ssim_corrected",
                        "ssim_uncorrected", "noise floor SSIM"], src="fig9_metrics.csv"))
    for f in figures_matching(figdir, "fig9"):
        parts.append(img(f))
        used.add(f)
    lk = read_csv(os.path.join(d, "loop_kinds.csv"))
    if lk:
        parts.append("<h2>The loop by tracker kind — fig9-moderate, without and with prediction</h2>")
        parts.append("<p>The TR loop of each tracker kind (docs/trackers.md) on the Fig 9 moderate motion: "
                     "the VectOrient device corrects three degrees of freedom, the optical and navigator "
                     "kinds six. Per-line errors against the ground truth: RMS over all lines, over the lines "
                     "acquired while the object turned faster than 1°/s (moving) and the others (static), "
                     "without the prediction (unpredicted), the fitted effective delay, misses, replies the "
                     "gate (2° / 1 mm per update) held back, and the FOV shift's error. The images of the "
                     "kinds, against truth correction and the noise floor, are measured by "
                     "TrackerKinds.* (docs/trackers.md, docs/realtime.md).</p>")
        parts.append(table(lk, list(lk[0].keys()), src="loop_kinds.csv"))
    sh = read_csv(os.path.join(d, "spin_history.csv"))
    if sh:
        parts.append("<h2>Spin history — what correction cannot remove</h2>")
        parts.append("<p>Each case simulated with spin history on and off, corrected with the true "
                     "rotation, against its own stationary scan: NRMSE over the object and over the "
                     "slab-edge bands (object voxels within the slab displacement plus one partition "
                     "of an edge).</p>")
        parts.append(table(sh, list(sh[0].keys()), src="spin_history.csv"))
    parts.append("<h2>Ablation — each device imperfection alone</h2>")
    abl = read_csv(os.path.join(d, "ablation.csv"))
    parts.append(table(abl, list(abl[0].keys()) if abl else [], src="ablation.csv"))
    for f in figures_matching(figdir, "ablation"):
        parts.append(img(f))
        used.add(f)
    sweep = read_csv(os.path.join(d, "compliance_sweep.csv"))
    parts.append(compliance_block(sweep, paper_t1))
    parts.append(claims_block(t1, read_csv(os.path.join(d, "fig9_metrics.csv")), sweep))
    rest = [f for f in figures_matching(figdir, "") if f not in used]
    if rest:
        parts.append("<h2>Other figures</h2>")
        parts.extend(img(f) for f in rest)
    parts.append("<h2>Run summary</h2>" + table(summary_rows, ["key", "value", "provenance", "source"]))
    parts.append("</body></html>")
    tmp = os.path.join(d, "report.html.partial")
    with open(tmp, "w") as f:
        f.write("\n".join(parts))
    os.replace(tmp, os.path.join(d, "report.html"))
    print(os.path.join(d, "report.html"))


if __name__ == "__main__":
    sys.exit(main())
