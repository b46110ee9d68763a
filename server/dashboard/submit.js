// Submit: drop (or pick) a .gltf/.glb, or choose a stored scene; the form is built from
// GET /v1/settings, so a new setting appears here by itself; submitting lands on the job.
import { api } from "./api.js";
import { clear, el, short, toast } from "./ui.js";

const MAIN_KEYS = ["preset", "bounces"];  // shown first; the rest under "More settings"

function settingInput(row) {
  const id = "set-" + row.key;
  const attrs = { id, name: row.key, "data-setting": row.key, title: row.doc };
  let input;
  if (row.type === "enum" || row.type === "bool" || row.type === "boolean") {
    const choices = row.choices || ["true", "false"];
    const label = row.default === null ? "(none)" : `default (${row.default})`;
    input = el("select", attrs, el("option", { value: "", text: label }),
               choices.map((c) => el("option", { value: String(c), text: String(c) })));
  } else {
    const integer = row.type === "int" || row.type === "integer";
    input = el("input", { ...attrs, type: "number", inputmode: integer ? "numeric" : "decimal",
                          step: integer ? 1 : "any", min: row.minimum, max: row.maximum,
                          placeholder: String(row.default) });
  }
  return el("div", { class: "field" }, el("label", { for: id, text: row.key }), input,
            el("small", { class: "muted", text: row.doc }));
}

function settingValue(row, raw) {
  if (raw === "") return undefined;
  if (row.type === "bool" || row.type === "boolean") return raw === "true";
  if (row.type === "enum") return raw;
  return Number(raw);
}

export async function submitPage(root, r, signal) {
  const [{ settings }, { scenes }] = await Promise.all([
    api("/v1/settings", { signal }), api("/v1/scenes", { signal })]);
  let scene = scenes.find((s) => s.id === r.params.get("scene")) || null;

  const file = el("input", { id: "scene-file", type: "file", accept: ".gltf,.glb,model/gltf-binary,model/gltf+json",
                             class: "visually-hidden" });
  const drop = el("label", { id: "drop", class: "drop", for: "scene-file", tabindex: "0", role: "button",
                             "aria-describedby": "scene-info" },
    el("strong", { text: "Drop a .gltf or .glb here" }), el("span", { class: "muted", text: "or press to choose a file" }));
  const info = el("p", { id: "scene-info", class: "muted", "aria-live": "polite" });
  const pick = el("select", { id: "scene-select" },
    el("option", { value: "", text: scenes.length ? "— a stored scene —" : "(no stored scenes)" }),
    scenes.slice().reverse().map((s) => el("option", { value: s.id, text: `${short(s.id)} · ${s.triangles} triangles · ${s.cameras} cameras` })));
  const camera = el("select", { id: "camera", name: "camera" });
  const width = el("input", { id: "width", type: "number", min: 1, max: 8192, value: 256, required: true });
  const height = el("input", { id: "height", type: "number", min: 1, max: 8192, value: 256, required: true });
  const priority = el("input", { id: "priority", type: "number", min: 0, max: 100, value: 50 });
  const byKey = Object.fromEntries(settings.map((s) => [s.key, s]));
  const main = MAIN_KEYS.filter((k) => byKey[k]).map((k) => settingInput(byKey[k]));
  const rest = settings.filter((s) => !MAIN_KEYS.includes(s.key));
  const go = el("button", { type: "submit", id: "submit", class: "primary", text: "Render", disabled: !scene });

  function showScene() {
    go.disabled = !scene;
    pick.value = scene ? scene.id : "";
    if (!scene) { info.textContent = "No scene yet."; clear(camera, el("option", { value: "", text: "default" })); return; }
    info.textContent = `Scene ${short(scene.id)}: ${scene.triangles} triangles, ${scene.lights} lights, ` +
                       `${scene.emitters} emissive triangles, ${scene.cameras} cameras` +
                       (scene.warnings && scene.warnings.length ? ` (warnings: ${scene.warnings.join("; ")})` : "");
    clear(camera, scene.cameras ? [...Array(scene.cameras).keys()].map((i) => el("option", { value: i, text: "camera " + i }))
                                : el("option", { value: "", text: "default view" }));
  }

  async function upload(f) {
    if (!f) return;
    const glb = f.name.toLowerCase().endsWith(".glb");
    if (!glb && !f.name.toLowerCase().endsWith(".gltf")) return toast("Scenes are .gltf or .glb files", "error");
    info.textContent = `Uploading ${f.name} (${f.size} bytes)…`;
    try {
      scene = await api("/v1/scenes", { method: "POST", body: f, type: glb ? "model/gltf-binary" : "model/gltf+json" });
      if (!pick.querySelector(`option[value="${scene.id}"]`))
        pick.append(el("option", { value: scene.id, text: `${short(scene.id)} · ${f.name}` }));
      showScene();
      toast(`Uploaded ${f.name}`);
    } catch (e) {
      info.textContent = `${f.name}: ${e.message}` + (e.where ? ` (at ${e.where})` : "");
      scene = null;
      go.disabled = true;
    }
  }
  file.addEventListener("change", () => upload(file.files[0]));
  drop.addEventListener("keydown", (ev) => { if (ev.key === "Enter" || ev.key === " ") { ev.preventDefault(); file.click(); } });
  drop.addEventListener("dragover", (ev) => { ev.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (ev) => { ev.preventDefault(); drop.classList.remove("over"); upload(ev.dataTransfer.files[0]); });
  pick.addEventListener("change", () => { scene = scenes.find((s) => s.id === pick.value) || null; showScene(); });

  const form = el("form", { id: "submit-form", class: "card" },
    el("h2", { text: "Job" }),
    el("div", { class: "grid" },
      el("div", { class: "field" }, el("label", { for: "camera", text: "Camera" }), camera),
      el("div", { class: "field" }, el("label", { for: "width", text: "Width" }), width),
      el("div", { class: "field" }, el("label", { for: "height", text: "Height" }), height),
      el("div", { class: "field" }, el("label", { for: "priority", text: "Priority" }), priority),
      main),
    el("details", { id: "more-settings" }, el("summary", { text: `More settings (${rest.length})` }),
       el("div", { class: "grid" }, rest.map(settingInput))),
    el("p", { class: "error", id: "submit-error", role: "alert" }),
    go);
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const s = {};
    for (const input of form.querySelectorAll("[data-setting]")) {
      const v = settingValue(byKey[input.dataset.setting], input.value);
      if (v !== undefined) s[input.dataset.setting] = v;
    }
    const body = { scene: scene.id, width: +width.value, height: +height.value, priority: +priority.value,
                   settings: s };
    if (camera.value !== "") body.camera = +camera.value;
    go.disabled = true;
    try {
      const job = await api("/v1/jobs", { method: "POST", json: body });
      location.hash = "#/job/" + job.id;
    } catch (e) {
      form.querySelector("#submit-error").textContent = e.message + (e.where ? ` (${e.where})` : "");
      go.disabled = false;
    }
  });

  clear(root, el("h1", { text: "Submit a render" }),
        el("section", { class: "card" }, el("h2", { text: "Scene" }), drop, file,
           el("div", { class: "field" }, el("label", { for: "scene-select", text: "Or a stored scene" }), pick), info),
        form);
  showScene();
}
