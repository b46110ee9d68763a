// The dashboard's shell: the login page when the daemon wants a token, the nav, and a hash
// router that mounts one page at a time (each page gets an AbortSignal that ends its streams).
import { session, setToken, token, whenUnauthorized } from "./api.js";
import { clear, el, route } from "./ui.js";
import { jobsPage } from "./jobs.js";
import { jobPage } from "./job.js";
import { submitPage } from "./submit.js";
import { scenesPage } from "./scenes.js";
import { comparePage } from "./compare.js";

const pages = { jobs: jobsPage, job: jobPage, submit: submitPage, scenes: scenesPage,
                compare: comparePage };
const main = document.getElementById("main");
const nav = document.getElementById("nav");
const logout = document.getElementById("logout");
let current = null;   // AbortController of the mounted page
let needsToken = false;

function loginPage(message) {
  if (current) current.abort();
  current = null;
  nav.hidden = true;
  logout.hidden = true;
  const input = el("input", { id: "token", type: "password", autocomplete: "current-password",
                              required: true, "aria-describedby": "login-help" });
  const error = el("p", { id: "login-error", class: "error", role: "alert", text: message || "" });
  const form = el("form", { id: "login", class: "card narrow" },
    el("h1", { text: "Log in" }),
    el("p", { id: "login-help", class: "muted",
              text: "This pbgid needs its API token (the contents of --token-file)." }),
    el("label", { for: "token", text: "Token" }), input, error,
    el("button", { type: "submit", class: "primary", text: "Log in" }));
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    let s;
    try {
      s = await session(input.value);
    } catch (e) {  // a token with characters no header can carry, or the daemon gone
      error.textContent = e.message;
      return;
    }
    if (!s.authorized) {
      error.textContent = "That token is not accepted.";
      input.select();
      return;
    }
    setToken(input.value);
    mount();
  });
  clear(main, form);
  input.focus();
}

function mount() {
  if (current) current.abort();
  current = new AbortController();
  nav.hidden = false;
  logout.hidden = !needsToken;
  const r = route();
  for (const a of nav.querySelectorAll("a")) {
    const here = a.dataset.page === r.page || (r.page === "job" && a.dataset.page === "jobs");
    here ? a.setAttribute("aria-current", "page") : a.removeAttribute("aria-current");
  }
  const page = pages[r.page] || jobsPage;
  const root = el("div", { class: "page page-" + r.page });
  clear(main, root);
  page(root, r, current.signal).catch((e) => {
    if (!current.signal.aborted)
      root.append(el("p", { class: "error", role: "alert", text: e.message }));
  });
}

async function start() {
  const s = await session(token());
  needsToken = s.token_required;
  if (!s.authorized) {
    const had = token();
    setToken("");
    return loginPage(had ? "The stored token is no longer accepted." : "");
  }
  mount();
}

function unreachable(e) {
  clear(main, el("div", { class: "card narrow" }, el("h1", { text: "pbgid does not answer" }),
                 el("p", { class: "error", role: "alert", text: e.message }),
                 el("button", { type: "button", class: "primary", text: "Try again", onclick: () => start().catch(unreachable) })));
}

whenUnauthorized(() => { setToken(""); loginPage("The daemon refused the token; log in again."); });
logout.addEventListener("click", () => { setToken(""); loginPage(""); });
window.addEventListener("hashchange", () => { if (!nav.hidden) mount(); });
start().catch(unreachable);
