// The live run's limits and their state: the machine (outer) layer from /api/machine, the run's
// own (inner) layer from the run; latched trips in red, and Reset (with the operator's reason,
// which the audit trail keeps) once something is latched. Values are SI (N, N·m, m, rad).

import { get, post } from "./api.js";
import { h } from "./dom.js";
import { toast } from "./status.js";
import * as u from "./units.js";

const LABELS = {
  wrench: u.WRENCH, following_error: u.WRENCH, specimen_protect: u.WRENCH, break_detect: u.WRENCH,
  displacement: u.DOF, leg_force: [1, 2, 3, 4, 5, 6].map((k) => `leg ${k}`),
};

const num = (v) => (v === null || v === undefined ? "—" : String(Number(Number(v).toPrecision(4))));

const thresholds = (kind, cfg) => {
  const values = cfg.abs || cfg.min_command;
  if (Array.isArray(values)) {
    const labels = LABELS[kind] || [];
    return values.map((v, i) => (v === null ? null : `${labels[i] ?? i} ${num(v)}`)).filter(Boolean).join(", ");
  }
  return cfg.margin_m !== undefined ? `margin ${num(cfg.margin_m)} m` : "";
};

const machineThresholds = (lim) =>
  lim.channels.map((c) => `${c.channel} ${num(c.upper)}`).join(", ");

function rows(machine, run) {
  const tripped = new Set(machine.tripped || []);
  const row = (layer, kind, action, text, name) => {
    const latched = tripped.has(name);
    return h("tr", { "data-testid": `limit-${name}` },
      h("td", { text: layer }), h("td", { text: kind }), h("td", { text: action }), h("td", { class: "muted", text }),
      h("td", { class: latched ? "tripped" : "" }, latched ? "TRIPPED" : "ok"));
  };
  const out = machine.limits.filter((l) => l.enabled)
    .map((l) => row("machine", l.kind, l.action, machineThresholds(l), l.name));
  for (const [kind, cfg] of Object.entries(run.limits || {})) {
    if (cfg && typeof cfg === "object" && cfg.enabled) out.push(row("run", kind, cfg.action, thresholds(kind, cfg), `run.${kind}`));
  }
  return { out, latched: tripped.size > 0 };
}

// The card and a refresh(machine) to call with each /api/machine answer (or on a timer).
export function limitsCard(run) {
  const tbody = h("tbody", {});
  const reset = h("button", { class: "danger", hidden: true, "data-min-role": "operator", "data-testid": "limits-reset" }, "Reset trip…");
  reset.addEventListener("click", async () => {
    const reason = prompt("Reset the latched limit trip. Why is it safe to go on? (kept in the audit trail)");
    if (!reason || !reason.trim()) return;
    try {
      await post(`/api/runs/${run.id}/reset`, { reason });
      toast("reset sent: resume or stop", "info");
    } catch (err) {
      toast(`Not reset: ${err.message}`, "error");
    }
  });
  const note = run.limits ? "" : "This run adds no limits of its own: the machine's apply.";
  const card = h("section", { class: "card", "data-testid": "live-limits" },
    h("div", { class: "page-head" }, h("h2", { text: "Limits" }), reset),
    note ? h("p", { class: "muted", text: note }) : null,
    h("table", { class: "table limits-table" },
      h("thead", {}, h("tr", {}, ["Layer", "Limit", "Action", "Thresholds (SI)", "State"].map((t) => h("th", { text: t })))),
      tbody));
  const refresh = async () => {
    const machine = await get("/api/machine").catch(() => null);
    if (!machine) return;
    const { out, latched } = rows(machine.live_run === run.id ? machine : { ...machine, tripped: [] }, run);
    tbody.replaceChildren(...out);
    reset.hidden = !latched;
  };
  return { card, refresh };
}
