// The single page: a hash router over the console's pages; the status bar is always shown.

import { login, logout, openAuthed, session, whoami } from "./api.js";
import { h } from "./dom.js";
import { startStatusBar, toast } from "./status.js";
import * as profiles from "./pages/profiles.js";
import * as specimens from "./pages/specimens.js";
import * as setup from "./pages/setup.js";
import * as live from "./pages/live.js";
import * as history from "./pages/history.js";
import * as detail from "./pages/detail.js";
import * as users from "./pages/users.js";
import * as keys from "./pages/keys.js";
import * as audit from "./pages/audit.js";

const routes = [
  [/^#\/profiles\/new$/, (m, el) => profiles.edit(el, null)],
  [/^#\/profiles\/([^/]+)\/edit$/, (m, el) => profiles.edit(el, m[1])],
  [/^#\/profiles\/([^/]+)\/v\/(\d+)$/, (m, el) => profiles.view(el, m[1], Number(m[2]))],
  [/^#\/profiles\/([^/]+)$/, (m, el) => profiles.view(el, m[1])],
  [/^#\/profiles$/, (m, el) => profiles.list(el)],
  [/^#\/specimens$/, (m, el) => specimens.page(el)],
  [/^#\/setup(?:\?profile=([^&]+))?$/, (m, el) => setup.page(el, m[1])],
  [/^#\/live\/(\d+)$/, (m, el) => live.page(el, Number(m[1]))],
  [/^#\/live$/, (m, el) => live.page(el, null)],
  [/^#\/runs\/(\d+)$/, (m, el) => detail.page(el, Number(m[1]))],
  [/^#\/runs$/, (m, el) => history.page(el)],
  [/^#\/users$/, (m, el) => users.page(el)],
  [/^#\/keys$/, (m, el) => keys.page(el)],
  [/^#\/audit$/, (m, el) => audit.page(el)],
];

let cleanup = null;
let generation = 0;

// Each page renders into its own container. Pages load asynchronously: when the hash changes
// again before a page has loaded (a link followed at once after the login, a redirect), the
// late page is left in its detached container and its timers are stopped — two pages never
// share the view (a Start button of the one before would start the wrong profile).
async function route() {
  const mine = ++generation;
  const hash = location.hash || "#/setup";
  if (cleanup) {
    cleanup();
    cleanup = null;
  }
  const el = h("div", { class: "page", "data-route": hash });
  document.getElementById("view").replaceChildren(el);
  document.querySelectorAll(".nav a").forEach((a) => {
    a.classList.toggle("active", hash.startsWith(a.getAttribute("href")));
  });
  for (const [re, show] of routes) {
    const m = hash.match(re);
    if (m) {
      try {
        const done = (await show(m, el)) || null;
        if (mine === generation) cleanup = done;
        else if (done) done();
      } catch (err) {
        el.innerHTML = `<p class="error">Could not show this page: ${err.message}</p>`;
      }
      return;
    }
  }
  el.innerHTML = `<p class="error">No page ${hash}</p>`;
}

// -- login, logout, the role on the body (CSS hides or greys what the role may not do) --------
const $ = (id) => document.getElementById(id);

function showUser() {
  const u = session.user;
  document.body.classList.remove(...[...document.body.classList].filter((c) => c.startsWith("role-")));
  if (u) document.body.classList.add(`role-${u.role}`);
  $("sb-user").textContent = u ? `${u.username} (${u.role})` : "not logged in";
  $("logout").hidden = !u;
}

function showLogin(message = "") {
  session.user = null;
  showUser();
  const err = document.querySelector('[data-testid="login-error"]');
  err.textContent = message;
  err.hidden = !message;
  $("login").hidden = false;
  $("login-form").elements.username.focus();
}

$("login-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const f = e.target.elements;
  try {
    await login(f.username.value, f.password.value);
  } catch (err) {
    showLogin(err.status === 429 ? "Too many attempts: wait a minute." : "Wrong user or password.");
    return;
  }
  f.password.value = "";
  $("login").hidden = true;
  showUser();
  route();
});

$("logout").addEventListener("click", async () => {
  await logout().catch(() => {});
  showLogin();
});

window.addEventListener("auth-required", () => {
  if ($("login").hidden) showLogin("Your session has ended: log in again.");
});

// Reports and downloads need the token: fetched by script, then opened or saved.
document.addEventListener("click", (e) => {
  const a = e.target.closest("a[data-authed]");
  if (!a) return;
  e.preventDefault();
  openAuthed(a.getAttribute("href"), { download: a.hasAttribute("download") }).catch((err) =>
    toast(`Download failed: ${err.message}`, "error"));
});

startStatusBar();
window.addEventListener("hashchange", () => session.user && route());
whoami().then((u) => {
  showUser();
  if (u) route();
  else showLogin();
});
