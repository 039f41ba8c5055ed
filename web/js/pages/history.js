// Run history: search and filters (state, profile, operator, dates), paged.

import { get } from "../api.js";
import { h, when } from "../dom.js";
import { duration } from "../units.js";

const STATES = ["", "created", "running", "finished", "aborted", "fault", "interrupted", "failed"];
const PAGE = 25;

export async function page(el) {
  const search = h("input", { type: "search", placeholder: "search (profile, operator, reason…)", "data-testid": "history-search" });
  const state = h("select", { "data-testid": "history-state" }, STATES.map((s) => h("option", { value: s }, s || "any state")));
  const profile = h("input", { type: "text", placeholder: "profile" });
  const operator = h("input", { type: "text", placeholder: "operator" });
  const since = h("input", { type: "date", title: "since" });
  const until = h("input", { type: "date", title: "until" });
  const tbody = h("tbody", {});
  const info = h("span", { class: "muted" });
  let offset = 0;

  async function load() {
    const q = new URLSearchParams({ limit: PAGE, offset });
    if (search.value) q.set("search", search.value);
    if (state.value) q.set("state", state.value);
    if (profile.value) q.set("profile", profile.value);
    if (operator.value) q.set("operator", operator.value);
    if (since.value) q.set("since", `${since.value}T00:00:00`);
    if (until.value) q.set("until", `${until.value}T23:59:59`);
    const page = await get(`/api/runs?${q}`);
    info.textContent = `${page.total} runs · ${offset + 1}–${Math.min(offset + PAGE, page.total)}`;
    tbody.replaceChildren(...page.items.map((r) => h("tr", {},
      h("td", {}, h("a", { href: `#/runs/${r.id}` }, `#${r.id}`)),
      h("td", {}, `${r.profile} v${r.profile_version}`), h("td", { text: r.variant }),
      h("td", {}, h("span", { class: `pill state-${r.state}` }, r.state)),
      h("td", { text: r.end_reason || "" }), h("td", { text: r.operator }),
      h("td", { text: when(r.started_at || r.created_at) }), h("td", { text: duration(r.duration_s) }),
      h("td", { text: `${r.cycles_done} / ${r.cycles_target}` }))));
  }
  const apply = () => {
    offset = 0;
    load();
  };
  for (const i of [search, profile, operator]) i.addEventListener("input", apply);
  for (const i of [state, since, until]) i.addEventListener("change", apply);
  el.append(
    h("h1", { text: "Run history" }),
    h("div", { class: "filters" }, search, state, profile, operator, since, until,
      h("button", { onclick: () => { offset = Math.max(0, offset - PAGE); load(); } }, "‹"),
      h("button", { onclick: () => { offset += PAGE; load(); } }, "›"), info),
    h("table", { class: "table", "data-testid": "history" },
      h("thead", {}, h("tr", {}, ["Run", "Profile", "Variant", "State", "End reason", "Operator", "Started", "Duration", "Cycles"].map((t) => h("th", { text: t })))),
      tbody),
  );
  await load();
  const t = setInterval(load, 5000);
  return () => clearInterval(t);
}
