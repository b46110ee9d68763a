// Small DOM helpers and formatting shared by the pages.
export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (k === "dataset") Object.assign(e.dataset, v);
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

export function clear(node, ...children) {
  node.replaceChildren(...children.flat().filter((c) => c !== null && c !== undefined));
  return node;
}

export function toast(message, kind = "info") {
  const t = document.getElementById("toast");
  t.className = kind;
  t.textContent = message;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { t.textContent = ""; t.className = ""; }, 6000);
}

export function short(id) { return id ? id.slice(0, 8) : ""; }

export function ms(v) {
  if (v === undefined || v === null) return "–";
  if (v < 1) return v.toFixed(2) + " ms";
  if (v < 1000) return Math.round(v) + " ms";
  if (v < 60000) return (v / 1000).toFixed(v < 10000 ? 2 : 1) + " s";
  return Math.floor(v / 60000) + " min " + Math.round((v % 60000) / 1000) + " s";
}

export function bytes(n) {
  if (n === undefined || n === null) return "–";
  const u = ["B", "KiB", "MiB", "GiB", "TiB"];
  let i = 0;
  while (n >= 1024 && i < u.length - 1) { n /= 1024; i++; }
  return (i ? n.toFixed(1) : n) + " " + u[i];
}

export function num(v, digits = 4) {
  if (typeof v !== "number") return v === undefined || v === null ? "–" : String(v);
  if (Number.isInteger(v)) return v.toLocaleString("en");
  const a = Math.abs(v);
  return a !== 0 && (a < 1e-3 || a >= 1e6) ? v.toExponential(3) : v.toPrecision(digits);
}

export function when(iso) {
  if (!iso) return "–";
  const d = new Date(iso);
  return isNaN(d) ? iso : d.toLocaleString("en-GB", { dateStyle: "short", timeStyle: "medium" });
}

export const TERMINAL = ["completed", "failed", "canceled"];

export function stateBadge(state) {
  return el("span", { class: "badge state-" + state, text: state });
}

export function progressBar(p, state) {
  const pct = Math.round((p || 0) * 100);
  // The width through the CSSOM: the page's CSP refuses inline style attributes.
  const fill = el("div", { class: "fill" });
  fill.style.width = pct + "%";
  return el("div", { class: "bar state-" + state, role: "progressbar", "aria-valuemin": "0",
                     "aria-valuemax": "100", "aria-valuenow": String(pct), "aria-label": "progress" },
            fill, el("span", { text: pct + "%" }));
}

/// A definition list of key/value pairs (objects shown as JSON).
export function table(obj, fmt = (k, v) => v) {
  const rows = Object.entries(obj || {}).map(([k, v]) =>
    el("tr", {}, el("th", { scope: "row", text: k }),
       el("td", {}, typeof v === "object" && v !== null ? JSON.stringify(v) : String(fmt(k, v)))));
  return el("table", { class: "kv" }, el("tbody", {}, rows));
}

/// A button that asks for a second click before it acts (no modal dialogs).
export function confirmButton(label, confirmLabel, action, attrs = {}) {
  let armed = false, timer = 0;
  const b = el("button", { type: "button", ...attrs, text: label });
  b.addEventListener("click", async () => {
    if (!armed) {
      armed = true;
      b.textContent = confirmLabel;
      b.classList.add("danger");
      timer = setTimeout(() => { armed = false; b.textContent = label; b.classList.remove("danger"); }, 4000);
      return;
    }
    clearTimeout(timer);
    armed = false;
    b.textContent = label;
    b.classList.remove("danger");
    b.disabled = true;
    try { await action(); } finally { b.disabled = false; }
  });
  return b;
}

/// Parses "#/page/arg?x=1" into {page, arg, params}.
export function route() {
  const h = location.hash.replace(/^#\/?/, "");
  const [path, query] = h.split("?");
  const [page, arg] = path.split("/");
  return { page: page || "jobs", arg: arg || "", params: new URLSearchParams(query || "") };
}
