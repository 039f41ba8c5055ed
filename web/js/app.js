// The single page: a hash router over the console's pages; the status bar is always shown.

import { startStatusBar } from "./status.js";
import * as profiles from "./pages/profiles.js";
import * as specimens from "./pages/specimens.js";
import * as setup from "./pages/setup.js";
import * as live from "./pages/live.js";
import * as history from "./pages/history.js";
import * as detail from "./pages/detail.js";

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
];

let cleanup = null;

async function route() {
  const hash = location.hash || "#/setup";
  const el = document.getElementById("view");
  if (cleanup) {
    cleanup();
    cleanup = null;
  }
  el.innerHTML = "";
  document.querySelectorAll(".nav a").forEach((a) => {
    a.classList.toggle("active", hash.startsWith(a.getAttribute("href")));
  });
  for (const [re, show] of routes) {
    const m = hash.match(re);
    if (m) {
      try {
        cleanup = (await show(m, el)) || null;
      } catch (err) {
        el.innerHTML = `<p class="error">Could not show this page: ${err.message}</p>`;
      }
      return;
    }
  }
  el.innerHTML = `<p class="error">No page ${hash}</p>`;
}

startStatusBar();
window.addEventListener("hashchange", route);
route();
