// Compare: two completed jobs side by side, the daemon's false-colour difference image and
// `pbgi compare`'s figures (A against reference B), and the settings that differ.
import { api } from "./api.js";
import { previewUrl, showImage } from "./job.js";
import { clear, el, num, short, toast, when } from "./ui.js";

export async function comparePage(root, r, signal) {
  const { jobs } = await api("/v1/jobs?state=completed&limit=200", { signal });
  const pick = (id, label, value) => el("div", { class: "field" }, el("label", { for: id, text: label }),
    el("select", { id }, el("option", { value: "", text: "— choose a completed job —" }),
       jobs.map((j) => el("option", { value: j.id, selected: j.id === value,
         text: `${short(j.id)} · ${j.width}×${j.height} · ${(j.settings || {}).preset || ""} b${(j.settings || {}).bounces ?? ""} · ${when(j.finished_at)}` }))));
  const a = r.params.get("a") || "", b = r.params.get("b") || "";
  const form = el("form", { class: "card grid", id: "compare-form" },
    pick("compare-a", "Image A", a), pick("compare-b", "Reference B", b),
    el("div", { class: "field end" }, el("button", { type: "submit", class: "primary", text: "Compare" })));
  const out = el("div", { id: "compare-out" });
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    location.hash = "#/compare?" + new URLSearchParams({ a: form.querySelector("#compare-a").value,
                                                         b: form.querySelector("#compare-b").value });
  });
  clear(root, el("h1", { text: "Compare" }), form, out);
  if (!a || !b) {
    out.append(el("p", { class: "muted", text: "Pick two completed jobs of the same size: a preset against a reference, or one setting against another." }));
    return;
  }
  const q = new URLSearchParams({ a, b });
  let m;
  try { m = await api("/v1/compare?" + q, { signal }); }
  catch (e) { out.append(el("p", { class: "error", role: "alert", text: e.message })); return; }
  const ja = jobs.find((j) => j.id === a) || {}, jb = jobs.find((j) => j.id === b) || {};
  const figure = (caption, id) => {
    const img = el("img", { id, alt: caption, width: m.width, height: m.height });
    return [el("figure", {}, img, el("figcaption", { text: caption })), img];
  };
  const [fa, ia] = figure(`A ${short(a)}`, "compare-img-a");
  const [fb, ib] = figure(`B ${short(b)} (reference)`, "compare-img-b");
  const [fd, id] = figure("Relative error |A−B| / (|B| + 0.01), log scale 0.001–1", "compare-diff");
  const keys = [...new Set([...Object.keys(ja.settings || {}), ...Object.keys(jb.settings || {})])]
    .filter((k) => JSON.stringify((ja.settings || {})[k]) !== JSON.stringify((jb.settings || {})[k]));
  const figures = [
    ["RMSE", m.rmse], ["relMSE", m.rel_mse], ["Mean |rel. error|", m.mean_abs_rel_error],
    ["Max |error|", `${num(m.max_abs_error)} at (${m.max_x}, ${m.max_y})`],
    ["Bias (mean A / mean B − 1)", m.bias], ["Fireflies", m.fireflies], ["Non-finite values", m.nonfinite]];
  if (m.blocks) figures.push([`Worst ${m.blocks.size}×${m.blocks.size} block`, m.blocks.worst],
                             [`p90 block`, m.blocks.p90], ["Edge blocks left out", m.blocks.edge_blocks]);
  clear(out,
    el("div", { class: "triple" }, fa, fb, fd),
    el("div", { class: "details" },
      el("section", { class: "card" }, el("h2", { text: "Figures" }),
        el("table", { class: "kv", id: "compare-figures" }, el("tbody", {}, figures.map(([k, v]) =>
          el("tr", {}, el("th", { scope: "row", text: k }), el("td", { text: typeof v === "number" ? num(v) : String(v) })))))),
      el("section", { class: "card" }, el("h2", { text: "Settings that differ" }),
        keys.length ? el("table", { class: "kv" }, el("tbody", {}, keys.map((k) => el("tr", {},
          el("th", { scope: "row", text: k }), el("td", { text: `${JSON.stringify((ja.settings || {})[k])} vs ${JSON.stringify((jb.settings || {})[k])}` })))))
          : el("p", { class: "muted", text: "None: the same settings." }))));
  try {
    await Promise.all([showImage(ia, previewUrl(a, "beauty", 0, ja.outputs || []), signal),
                       showImage(ib, previewUrl(b, "beauty", 0, jb.outputs || []), signal),
                       showImage(id, "/v1/compare/difference.png?" + q, signal)]);
  } catch (e) { if (!signal.aborted) toast(e.message, "error"); }
}
