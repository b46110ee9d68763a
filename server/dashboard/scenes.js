// Scenes with their jobs, and the point-cloud cache's figures; drop a scene, empty the cache.
import { api } from "./api.js";
import { bytes, clear, confirmButton, el, ms, num, short, toast } from "./ui.js";

export async function scenesPage(root, r, signal) {
  const cacheBox = el("section", { class: "card", id: "cache", "aria-label": "Point-cloud cache" });
  const sceneBox = el("section", { class: "card", id: "scenes" });
  clear(root, el("h1", { text: "Scenes & cache" }), cacheBox, sceneBox);

  async function drawCache(c) {
    c = c || await api("/v1/cache", { signal });
    const lookups = c.hits + c.misses;
    const g = c.geometry || {};
    clear(cacheBox, el("h2", { text: "Point-cloud cache" }),
      el("dl", { class: "facts" },
        fact("Entries", num(c.entries)), fact("Bytes", `${bytes(c.bytes)} of ${bytes(c.max_bytes)}`),
        fact("Hit rate", lookups ? `${(100 * c.hits / lookups).toFixed(1)}% (${c.hits} of ${lookups})` : "–"),
        fact("Hits", `${c.memory_hits} memory, ${c.disk_hits} disk, ${c.shared_hits} shared`),
        fact("Bakes", num(c.bakes)), fact("Evictions", num(c.evictions)),
        fact("On disk", `${num(c.disk_entries)} files, ${bytes(c.disk_bytes)}`),
        fact("Geometry level", `${num(g.entries)} entries, ${bytes(g.bytes)}, ${g.hits} hits`),
        fact("Time saved", ms(g.saved_ms))),
      el("div", { class: "buttons" },
        confirmButton("Empty cache", "Really empty the cache?", async () => {
          try { drawCache(await api("/v1/cache", { method: "DELETE" })); toast("Cache emptied"); }
          catch (e) { toast(e.message, "error"); }
        }, { id: "empty-cache" })));
  }

  async function drawScenes() {
    const [{ scenes }, { jobs }] = await Promise.all([
      api("/v1/scenes", { signal }), api("/v1/jobs?limit=1000", { signal })]);
    const byScene = new Map();
    for (const j of jobs) {
      if (!byScene.has(j.scene)) byScene.set(j.scene, []);
      byScene.get(j.scene).push(j);
    }
    const rows = scenes.slice().reverse().map((s) => {
      const js = byScene.get(s.id) || [];
      const active = js.filter((j) => j.state === "queued" || j.state === "running").length;
      return el("tr", { dataset: { id: s.id } },
        el("td", { "data-label": "Scene", class: "mono", title: s.id, text: short(s.id) }),
        el("td", { "data-label": "Format", text: s.format }),
        el("td", { "data-label": "Bytes", class: "num", text: bytes(s.bytes) }),
        el("td", { "data-label": "Triangles", class: "num", text: num(s.triangles) }),
        el("td", { "data-label": "Lights", class: "num", text: `${s.lights} + ${s.emitters} emissive` }),
        el("td", { "data-label": "Cameras", class: "num", text: String(s.cameras) }),
        el("td", { "data-label": "Jobs" }, js.length ? js.slice(0, 6).map((j) =>
          el("a", { href: "#/job/" + j.id, class: "mono tag", title: j.state, text: short(j.id) })) : "none",
          js.length > 6 ? ` +${js.length - 6}` : ""),
        el("td", { "data-label": "", class: "actions" },
          el("a", { class: "button small", href: "#/submit?scene=" + s.id, text: "Render" }),
          active ? el("span", { class: "muted", text: `${active} active` }) :
            confirmButton("Delete", "Really delete?", async () => {
              try { await api("/v1/scenes/" + s.id, { method: "DELETE" }); toast("Scene deleted"); drawScenes(); drawCache(); }
              catch (e) { toast(e.message, "error"); }
            }, { class: "small", "aria-label": "Delete scene " + short(s.id) })));
    });
    clear(sceneBox, el("h2", { text: `Scenes (${scenes.length})` }),
      scenes.length ? el("div", { class: "scroll" }, el("table", { class: "jobs" },
        el("thead", {}, el("tr", {}, ["Scene", "Format", "Bytes", "Triangles", "Lights", "Cameras", "Jobs", ""]
          .map((h) => el("th", { scope: "col", text: h })))),
        el("tbody", {}, rows))) : el("p", { class: "muted", text: "No scenes stored. Upload one on the Submit page." }));
  }
  await Promise.all([drawCache(), drawScenes()]);
}

function fact(label, value) {
  return el("div", {}, el("dt", { text: label }), el("dd", { text: String(value) }));
}
