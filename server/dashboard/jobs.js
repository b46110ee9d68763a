// The job list: newest first, filtered by state, paged, kept live by /v1/events (one stream for
// every job; an unknown job in it reloads the page of the list).
import { api, follow } from "./api.js";
import { TERMINAL, clear, el, ms, progressBar, short, stateBadge, toast, when } from "./ui.js";

const PAGE = 20;
const STATES = ["", "queued", "running", "completed", "failed", "canceled"];

function cacheText(job) {
  const c = job.cache || {};
  if (!c.point_cloud) return "–";
  if (c.point_cloud === "miss" && c.geometry === "hit") return "miss (geometry hit)";
  return c.point_cloud + (c.source && c.point_cloud === "hit" ? ` (${c.source})` : "");
}

export function jobCells(job, actions) {
  const t = job.timings_ms || {};
  return [
    el("td", { "data-label": "Job" },
       el("a", { href: "#/job/" + job.id, class: "mono", title: job.id, text: short(job.id) })),
    el("td", { "data-label": "State" }, stateBadge(job.state)),
    el("td", { "data-label": "Phase", text: job.phase || "–" }),
    el("td", { "data-label": "Progress", class: "wide" }, progressBar(job.progress, job.state)),
    el("td", { "data-label": "Attempt", class: "num", text: String(job.attempt ?? "–") }),
    el("td", { "data-label": "Priority", class: "num" }, actions.priority(job)),
    el("td", { "data-label": "Time", class: "num", title: `queued ${ms(t.queued)}` },
       t.total !== undefined ? ms(t.total) : job.state === "running" && job.started_at
         ? ms(Date.now() - Date.parse(job.started_at)) : "–"),
    el("td", { "data-label": "Cache", text: cacheText(job) }),
    el("td", { "data-label": "Created", text: when(job.created_at) }),
    el("td", { "data-label": "", class: "actions" }, actions.cancel(job)),
  ];
}

export async function jobsPage(root, r, signal) {
  const state = STATES.includes(r.params.get("state")) ? r.params.get("state") : "";
  const page = Math.max(0, parseInt(r.params.get("page") || "0", 10) || 0);
  const link = (s, p) => "#/jobs?" + new URLSearchParams({ state: s, page: String(p) });

  const filters = el("div", { class: "filters", role: "group", "aria-label": "Filter by state" },
    STATES.map((s) => el("a", { href: link(s, 0), class: "chip", "aria-current": s === state ? "true" : null,
                                 text: s || "all" })));
  const body = el("tbody", { id: "jobs-body" });
  const tbl = el("table", { class: "jobs", id: "jobs" },
    el("thead", {}, el("tr", {}, ["Job", "State", "Phase", "Progress", "Attempt", "Priority", "Time",
                                  "Cache", "Created", ""].map((h) => el("th", { scope: "col", text: h })))),
    body);
  const pager = el("nav", { class: "pager", "aria-label": "Pages of jobs" });
  const status = el("p", { class: "muted", id: "jobs-status" });
  clear(root, el("div", { class: "head" }, el("h1", { text: "Jobs" }),
                 el("a", { href: "#/submit", class: "button primary", text: "New job" })),
        filters, el("div", { class: "scroll" }, tbl), status, pager);

  const rows = new Map();  // id -> <tr>
  const actions = {
    cancel(job) {
      if (TERMINAL.includes(job.state)) return "";
      return el("button", { type: "button", class: "cancel", "aria-label": "Cancel job " + short(job.id),
                            text: "Cancel", onclick: async (ev) => {
        ev.target.disabled = true;
        try { update(await api(`/v1/jobs/${job.id}/cancel`, { method: "POST" })); }
        catch (e) { toast(e.message, "error"); ev.target.disabled = false; }
      } });
    },
    priority(job) {
      if (job.state !== "queued") return String(job.priority ?? "–");
      const change = (d) => async () => {
        const p = Math.min(100, Math.max(0, job.priority + d));
        try { update(await api(`/v1/jobs/${job.id}`, { method: "PATCH", json: { priority: p } })); }
        catch (e) { toast(e.message, "error"); }
      };
      return el("span", { class: "prio" },
        el("button", { type: "button", class: "small", "aria-label": `Lower priority of ${short(job.id)}`,
                       text: "−", onclick: change(-10) }),
        el("span", { class: "mono", text: String(job.priority) }),
        el("button", { type: "button", class: "small", "aria-label": `Raise priority of ${short(job.id)}`,
                       text: "+", onclick: change(10) }));
    },
  };

  // Progress events come every 300 ms: the cells with buttons are kept while the state and the
  // priority stay, so a click or the keyboard focus is never lost to a redraw.
  const BUTTON_CELLS = [5, 9];
  function update(job) {
    const tr = rows.get(job.id);
    if (!tr) return false;
    const cells = jobCells(job, actions);
    if (tr.dataset.state === job.state && tr.dataset.priority === String(job.priority))
      for (const i of BUTTON_CELLS) cells[i] = tr.children[i];
    const focused = tr.contains(document.activeElement) && !cells.includes(document.activeElement.closest("td"));
    tr.dataset.state = job.state;
    tr.dataset.priority = String(job.priority);
    tr.replaceChildren(...cells);
    if (focused) tr.querySelector("a").focus();
    return true;
  }

  async function load() {
    const limit = Math.min(1000, (page + 1) * PAGE);
    const q = new URLSearchParams({ limit: String(limit) });
    if (state) q.set("state", state);
    const { jobs } = await api("/v1/jobs?" + q, { signal });
    const shown = jobs.slice(page * PAGE, page * PAGE + PAGE);
    rows.clear();
    clear(body, shown.map((j) => {
      const tr = el("tr", { dataset: { id: j.id, state: j.state, priority: String(j.priority) } },
                    jobCells(j, actions));
      rows.set(j.id, tr);
      return tr;
    }));
    status.textContent = shown.length ? `Jobs ${page * PAGE + 1}–${page * PAGE + shown.length}` +
                                        (state ? `, ${state}` : "") : "No jobs" + (state ? " " + state : "") + ".";
    const more = jobs.length === limit && limit < 1000;
    clear(pager,
      page > 0 ? el("a", { href: link(state, page - 1), class: "button", rel: "prev", text: "← Newer" }) : null,
      more ? el("a", { href: link(state, page + 1), class: "button", rel: "next", text: "Older →" }) : null);
  }

  // At most one reload in flight per 300 ms: a running new job sends an event every tick, and a
  // debounce would put its reload off until it ended.
  let pending = 0;
  const reload = () => {
    if (pending) return;
    pending = setTimeout(() => {
      pending = 0;
      load().catch((e) => signal.aborted || toast(e.message, "error"));
    }, 300);
  };
  follow("/v1/events", (name, data) => {
    if (name === "ready") return reload();
    if (name !== "job") return;
    const matches = !state || data.state === state;
    if (rows.has(data.id) && matches) update(data);
    else if (rows.has(data.id) || (matches && page === 0)) reload();
  }, signal, (e) => toast("Event stream: " + e.message, "error"));
  await load();
}
