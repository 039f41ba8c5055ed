// The audit trail (engineer and admin): who did what and why, newest first; filters by actor,
// action (exact, or a prefix ending in "."), target (e.g. run:12); paged.

import { get } from "../api.js";
import { h, when } from "../dom.js";

const PAGE = 50;

const brief = (detail) => {
  const text = Object.keys(detail || {}).length ? JSON.stringify(detail) : "";
  return text.length > 160 ? `${text.slice(0, 157)}…` : text;
};

export async function page(el) {
  const actor = h("input", { type: "text", placeholder: "actor", "data-testid": "audit-actor" });
  const action = h("input", { type: "text", placeholder: "action (key. for a prefix)", "data-testid": "audit-action" });
  const target = h("input", { type: "text", placeholder: "target (run:12, user:eve)", "data-testid": "audit-target" });
  const tbody = h("tbody", {});
  const info = h("span", { class: "muted", "data-testid": "audit-info" });
  let offset = 0;
  let total = 0;

  async function load() {
    const q = new URLSearchParams({ limit: PAGE, offset });
    for (const [k, input] of [["actor", actor], ["action", action], ["target", target]]) {
      if (input.value.trim()) q.set(k, input.value.trim());
    }
    const page = await get(`/api/audit?${q}`);
    total = page.total;
    info.textContent = total ? `${total} entries · ${offset + 1}–${Math.min(offset + PAGE, total)}` : "no entries";
    tbody.replaceChildren(...page.items.map((e) => h("tr", { "data-testid": "audit-row" },
      h("td", { text: when(e.at) }), h("td", { text: e.actor }), h("td", {}, h("code", { text: e.action })),
      h("td", { text: e.target }), h("td", { text: e.reason }),
      h("td", { class: "muted", text: brief(e.detail), title: JSON.stringify(e.detail) }))));
  }
  let timer = null;
  const apply = () => {
    clearTimeout(timer);
    timer = setTimeout(() => { offset = 0; load(); }, 250);
  };
  for (const i of [actor, action, target]) i.addEventListener("input", apply);
  el.append(
    h("h1", { text: "Audit trail" }),
    h("div", { class: "filters" }, actor, action, target,
      h("button", { onclick: () => { offset = Math.max(0, offset - PAGE); load(); } }, "‹"),
      h("button", { onclick: () => { if (offset + PAGE < total) { offset += PAGE; load(); } } }, "›"), info),
    h("table", { class: "table", "data-testid": "audit" },
      h("thead", {}, h("tr", {}, ["When", "Actor", "Action", "Target", "Reason", "Detail"].map((t) => h("th", { text: t })))),
      tbody),
  );
  await load();
  return () => clearTimeout(timer);
}
