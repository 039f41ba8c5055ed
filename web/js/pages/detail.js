// Run detail: facts, figures, plots from the recorded data, events, cycles, downloads; an
// interrupted fatigue run offers Recover (from its last checkpoint, with the operator's reason).

import { get, post } from "../api.js";
import { h, when } from "../dom.js";
import { chart } from "../plot.js";
import { toast } from "../status.js";
import * as u from "../units.js";

function recoverButton(run) {
  const ck = run.checkpoint;
  if (run.state !== "interrupted" || !ck) return null;
  const b = h("button", { class: "primary", "data-min-role": "operator", "data-testid": "recover" },
    `Recover from cycle ${ck.cycles_done}…`);
  b.addEventListener("click", async () => {
    const reason = prompt(`Continue run #${run.id} from its checkpoint at cycle ${ck.cycles_done} ` +
      `(t = ${u.fmt(ck.program_time_s)} s)? Why is it safe to go on? (kept in the audit trail)`);
    if (!reason || !reason.trim()) return;
    try {
      await post(`/api/runs/${run.id}/recover`, { reason });
      toast(`run #${run.id} resumed from cycle ${ck.cycles_done}`, "info");
      location.hash = `#/live/${run.id}`;
    } catch (err) {
      toast(`Not recovered: ${err.message}`, "error");
    }
  });
  return b;
}

async function plots(el, run) {
  if (!run.rows) return;
  const every = Math.max(1, Math.ceil(run.rows / 3000));
  const chans = ["t", ...u.WRENCH.flatMap((w) => [`cmd_${w}`, `meas_${w}`]), ...u.DOF.map((d) => `disp_${d}`), ...u.DOF.map((d) => `kest_${d}`)];
  const data = await get(`/api/runs/${run.id}/data?format=json&every=${every}&channels=${chans.join(",")}`);
  const col = (name) => data.data.map((r) => r[data.columns.indexOf(name)]);
  const t = col("t");
  const box = (title) => {
    const d = h("div", { class: "plot" });
    el.append(d);
    return d;
  };
  u.WRENCH.forEach((w, i) => {
    const cmd = col(`cmd_${w}`), meas = col(`meas_${w}`);
    if (!cmd.some((v) => Math.abs(v ?? 0) > 1e-9)) return; // unloaded channel: noise only
    const p = chart(box(), { title: `${w}: command vs response (${u.wrenchUnit(i)})`, width: 560, height: 200,
      series: [{ label: "command", stroke: "#888", dash: [6, 4] }, { label: "measured", stroke: "#d62728" }] });
    p.setData([t, cmd.map((v) => u.wrench(v, i)), meas.map((v) => u.wrench(v, i))]);
  });
  const k = chart(box(), { title: "Estimated stiffness, translations (N/mm)", width: 560, height: 200,
    series: u.DOF.slice(0, 3).map((d, i) => ({ label: `k_${d}`, stroke: ["#d62728", "#2ca02c", "#1f77b4"][i] })) });
  k.setData([t, ...u.DOF.slice(0, 3).map((d, i) => col(`kest_${d}`).map((v) => u.stiff(v, i)))]);
}

export async function page(el, id) {
  const [run, events, cycles] = await Promise.all([
    get(`/api/runs/${id}`), get(`/api/runs/${id}/events?limit=500`), get(`/api/runs/${id}/cycles?limit=200`),
  ]);
  const fact = (k, v) => h("tr", {}, h("th", { text: k }), h("td", {}, v));
  const figures = (run.summary && run.summary.figures) || {};
  const plotBox = h("div", { class: "plots", "data-testid": "detail-plots" });
  el.append(
    h("div", { class: "page-head" }, h("h1", { text: `Run #${run.id} · ${run.profile} v${run.profile_version} · ${run.variant}` }),
      h("span", { class: `pill state-${run.state}`, "data-testid": "detail-state" }, run.state),
      run.progress ? h("a", { class: "button", href: `#/live/${run.id}` }, "Live view") : null,
      recoverButton(run)),
    h("div", { class: "downloads", "data-testid": "downloads" },
      h("a", { class: "button", href: `/api/runs/${id}/report?format=pdf`, target: "_blank", "data-testid": "report-pdf", "data-authed": true }, "Report (PDF)"),
      h("a", { class: "button", href: `/api/runs/${id}/report?format=html`, target: "_blank", "data-testid": "report-html", "data-authed": true }, "Report (HTML)"),
      ["csv", "parquet", "json", "jsonl"].map((f) => h("a", { class: "button", href: `/api/runs/${id}/data?format=${f}`, download: "", "data-authed": true }, `Data (${f.toUpperCase()})`))),
    h("div", { class: "columns" },
      h("table", { class: "facts" },
        fact("End reason", run.end_reason || "—"), fact("Operator", run.operator), fact("Station", run.station),
        fact("Machine", `${run.machine_name} (${run.machine_kind}, ${run.control_rate_hz} Hz)`),
        fact("Controller", run.controller.kind || JSON.stringify(run.controller)), fact("Pacing", run.pacing),
        fact("Created", when(run.created_at)), fact("Started", when(run.started_at)), fact("Ended", when(run.ended_at)),
        fact("Duration", u.duration(run.duration_s)), fact("Cycles", `${run.cycles_done} / ${run.cycles_target}`),
        fact("Rows", run.rows), fact("Missed deadlines", run.missed_deadlines),
        run.checkpoint ? fact("Checkpoint", `cycle ${run.checkpoint.cycles_done} · t = ${u.fmt(run.checkpoint.program_time_s)} s · ` +
          `${when(run.checkpoint.taken_at)} · ${Math.round(run.checkpoint.bytes / 1024)} kB`) : null),
      h("pre", { class: "figures", "data-testid": "figures" }, JSON.stringify(figures, null, 1).slice(0, 3000))),
    h("h2", { text: "Plots" }), plotBox,
    h("h2", { text: "Events" }),
    h("table", { class: "table", "data-testid": "detail-events" },
      h("thead", {}, h("tr", {}, ["t (s)", "Kind", "Message"].map((x) => h("th", { text: x })))),
      h("tbody", {}, events.map((e) => h("tr", { class: ["fault", "trip", "limit"].some((f) => e.kind.includes(f)) ? "event-bad" : "" },
        h("td", { text: u.fmt(e.t) }), h("td", { text: e.kind }), h("td", { text: e.message }))))),
    h("h2", { text: "Cycles (peak / valley)" }),
    h("table", { class: "table" },
      h("thead", {}, h("tr", {}, ["Channel", "Cycle", "Peak", "Valley", "Cmd peak", "Cmd valley", "Stiffness"].map((x) => h("th", { text: x })))),
      h("tbody", {}, cycles.slice(0, 60).map((c) => {
        const i = u.WRENCH.indexOf(c.channel);
        const w = (v) => `${u.fmt(u.wrench(v, i))} ${u.wrenchUnit(i)}`;
        return h("tr", {}, h("td", { text: c.channel }), h("td", { text: c.cycle }), h("td", { text: w(c.peak) }),
          h("td", { text: w(c.valley) }), h("td", { text: w(c.cmd_peak) }), h("td", { text: w(c.cmd_valley) }),
          h("td", { text: c.stiffness === null ? "—" : `${u.fmt(u.stiff(c.stiffness, i))} ${u.stiffUnit(i)}` }));
      }))),
  );
  await plots(plotBox, run).catch((err) => plotBox.append(h("p", { class: "error" }, `plots: ${err.message}`)));
}
