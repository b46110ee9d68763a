// One job: its image (AOV and exposure previews rendered by the daemon), settings, stats and
// timings, downloads, and cancel / priority while it is still going.
import { api, blob, follow } from "./api.js";
import { TERMINAL, clear, el, ms, num, progressBar, short, stateBadge, table, toast, when } from "./ui.js";

const LABELS = { beauty: "Beauty", direct: "Direct", indirect: "Indirect (GI)", emission: "Emission",
                 albedo: "Albedo", normal: "Normal", depth: "Depth" };
const RADIANCE = ["beauty", "direct", "indirect", "emission"];

/// The URL of a job's preview: the PNG itself for beauty at exposure 0 (when it asked for one).
export function previewUrl(id, aov, exposure, outputs = ["png"]) {
  if (aov === "beauty" && exposure === 0 && outputs.includes("png")) return `/v1/jobs/${id}/output.png`;
  return `/v1/jobs/${id}/output.png?` + new URLSearchParams({ aov, exposure: String(exposure) });
}

/// Shows the blob at `url` in `img` (revoking the previous one). Only the latest request for
/// an <img> is shown: a slower answer to an earlier one (exposure dragged fast) is dropped.
export async function showImage(img, url, signal) {
  const ticket = (img.ticket || 0) + 1;
  img.ticket = ticket;
  const b = await blob(url, signal);
  if (img.ticket !== ticket) return false;
  const old = img.src;
  await new Promise((resolve, reject) => {
    img.onload = resolve;
    img.onerror = () => reject(new Error("the image did not decode"));
    img.src = URL.createObjectURL(b);
  });
  img.dataset.src = url;
  if (old.startsWith("blob:") && old !== img.src) URL.revokeObjectURL(old);
  return true;
}

async function download(url, name) {
  const a = el("a", { href: URL.createObjectURL(await blob(url)), download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

export async function jobPage(root, r, signal) {
  const id = r.arg;
  if (!/^[0-9a-f]{32}$/.test(id)) throw new Error("not a job id: " + id);
  let job = await api(`/v1/jobs/${id}`, { signal });

  const header = el("div", { class: "head" });
  const summary = el("div", { class: "summary", id: "job-summary" });
  const viewer = el("section", { class: "viewer card", "aria-label": "Image" });
  const details = el("div", { class: "details" });
  clear(root, header, summary, viewer, details);

  function drawHeader() {
    const buttons = [];
    if (!TERMINAL.includes(job.state))
      buttons.push(el("button", { type: "button", id: "cancel", text: "Cancel", onclick: async () => {
        try { job = await api(`/v1/jobs/${id}/cancel`, { method: "POST" }); draw(); }
        catch (e) { toast(e.message, "error"); }
      } }));
    if (job.state === "queued") {
      const input = el("input", { id: "priority", type: "number", min: 0, max: 100, value: job.priority,
                                  class: "short" });
      buttons.push(el("form", { class: "inline", onsubmit: async (ev) => {
        ev.preventDefault();
        try { job = await api(`/v1/jobs/${id}`, { method: "PATCH", json: { priority: +input.value } }); draw(); }
        catch (e) { toast(e.message, "error"); }
      } }, el("label", { for: "priority", text: "Priority" }), input,
         el("button", { type: "submit", text: "Set" })));
    }
    if (job.state === "completed")
      buttons.push(el("a", { class: "button", href: "#/compare?a=" + id, text: "Compare…" }));
    clear(header, el("h1", {}, "Job ", el("span", { class: "mono", title: id, text: short(id) })),
          el("div", { class: "buttons" }, buttons));
  }

  function drawSummary() {
    const t = job.timings_ms || {};
    const c = job.cache || {};
    clear(summary,
      el("dl", { class: "facts" },
        fact("State", stateBadge(job.state)), fact("Phase", job.phase || "–"),
        fact("Progress", progressBar(job.progress, job.state)), fact("Attempt", job.attempt),
        fact("Priority", job.priority), fact("Size", `${job.width}×${job.height}`),
        fact("Total", ms(t.total)), fact("Point cloud", c.point_cloud || "–"),
        fact("Scene", el("span", { class: "mono", title: job.scene, text: short(job.scene) })),
        fact("Created", when(job.created_at)), fact("Finished", when(job.finished_at))),
      job.error ? el("p", { class: "error", role: "alert", text: `${job.error.code}: ${job.error.message}` }) : null);
  }

  let viewerDrawn = false;
  async function drawViewer() {
    if (job.state !== "completed") {
      clear(viewer, el("p", { class: "muted", text: TERMINAL.includes(job.state) ?
                               "No image: the job " + job.state + "." : "The image appears when the job completes." }));
      return;
    }
    if (viewerDrawn) return;
    viewerDrawn = true;
    const outputs = job.outputs || [];
    const { aovs } = await api(`/v1/jobs/${id}/aovs`, { signal });
    const img = el("img", { id: "job-image", alt: "Render of job " + short(id), width: job.width,
                            height: job.height });
    let aov = "beauty", exposure = 0;
    const expo = el("input", { id: "exposure", type: "range", min: -6, max: 6, step: 0.5, value: 0,
                               "aria-describedby": "exposure-value" });
    const expoValue = el("output", { id: "exposure-value", for: "exposure", text: "0 EV" });
    const group = el("div", { class: "aovs", role: "radiogroup", "aria-label": "Layer" });
    const refresh = async () => {
      expo.disabled = !RADIANCE.includes(aov);
      const e = RADIANCE.includes(aov) ? exposure : 0;
      try {
        const shown = aov;
        if (await showImage(img, previewUrl(id, shown, e, outputs), signal)) img.dataset.aov = shown;
      }
      catch (err) { if (!signal.aborted) toast(err.message, "error"); }
    };
    for (const a of aovs) {
      const input = el("input", { type: "radio", name: "aov", id: "aov-" + a, value: a, checked: a === "beauty" });
      input.addEventListener("change", () => { aov = a; refresh(); });
      group.append(el("label", { class: "chip", for: "aov-" + a }, input, LABELS[a] || a));
    }
    expo.addEventListener("input", () => { expoValue.textContent = `${expo.value > 0 ? "+" : ""}${expo.value} EV`; });
    expo.addEventListener("change", () => { exposure = parseFloat(expo.value); refresh(); });
    const downloads = el("div", { class: "buttons" }, outputs.map((f) =>
      el("button", { type: "button", id: "download-" + f, text: "Download " + f.toUpperCase(),
                     onclick: () => download(`/v1/jobs/${id}/output.${f}`, `${short(id)}.${f}`).catch((e) => toast(e.message, "error")) })));
    clear(viewer, el("div", { class: "frame" }, img),
          el("div", { class: "controls" }, group,
             el("div", { class: "exposure" }, el("label", { for: "exposure", text: "Exposure" }), expo, expoValue),
             downloads));
    await refresh();
  }

  function drawDetails() {
    const t = job.timings_ms || {};
    clear(details,
      section("Timings", table(t, (k, v) => ms(v))),
      section("Cache", table(job.cache)),
      section("Settings", table(job.settings)),
      section("Camera", table(typeof job.camera === "object" ? job.camera : { index: job.camera })),
      job.stats ? section("Stats", table(job.stats, (k, v) => num(v))) : null,
      section("Phases", el("p", { text: (job.phases || []).join(" → ") || "–" })));
  }

  function draw() {
    drawHeader();
    drawSummary();
    drawDetails();
    return drawViewer();
  }
  await draw();
  if (!TERMINAL.includes(job.state)) {
    follow(`/v1/jobs/${id}/events`, (name, data) => {
      if (name === "progress") {
        const was = job.state;
        job = { ...job, ...data };
        drawSummary();
        if (job.state !== was) drawHeader();  // redrawn only then, so focus stays on its buttons
      } else {
        // The last event, named after the final state, carries the whole job.
        job = data;
        draw().catch((e) => signal.aborted || toast(e.message, "error"));
        return true;
      }
    }, signal, (e) => toast("Event stream: " + e.message, "error"));
  }
}

function fact(label, value) {
  return el("div", {}, el("dt", { text: label }), el("dd", {}, value instanceof Node ? value : String(value ?? "–")));
}

function section(title, content) {
  return el("section", { class: "card" }, el("h2", { text: title }), content);
}
