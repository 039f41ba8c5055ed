// The live run: progress, state, live values in display units, faults at once, end reason,
// a rolling command-vs-response chart, the event log, and the viser 3-D view (own port).

import { get, post, token } from "../api.js";
import { h } from "../dom.js";
import { Rolling, chart } from "../plot.js";
import { alarm, toast } from "../status.js";
import { limitsCard } from "../limits.js";
import * as u from "../units.js";

const FAULTS = ["fault", "trip", "limit"];
const TERMINAL = ["finished", "aborted", "fault", "tripped", "interrupted", "failed"];
const WINDOW = 30; // live messages in flight (~1 s of frames)
const ACK_EVERY = 5;

function valuesTable() {
  const cell = (id) => h("td", { class: "num", "data-testid": `val-${id}` }, "—");
  const rows = [
    ["Command", "cmd", (i) => u.wrenchUnit(i)],
    ["Measured", "meas", (i) => u.wrenchUnit(i)],
    ["Deformation", "disp", (i) => u.dispUnit(i)],
    ["Stiffness (est.)", "kest", (i) => u.stiffUnit(i)],
  ];
  return h("table", { class: "table values", "data-testid": "live-values" },
    h("thead", {}, h("tr", {}, h("th", {}), u.WRENCH.map((w, i) => h("th", { text: `${w} / ${u.DOF[i]}` })))),
    h("tbody", {}, rows.map(([label, key, unit]) => h("tr", {}, h("th", {}, label),
      u.WRENCH.map((w, i) => h("td", { class: "num" }, h("span", { "data-testid": `val-${key}-${i}` }, "—"), h("span", { class: "unit", text: ` ${unit(i)}` }))))),
      h("tr", { "data-testid": "leg-row", hidden: true }, h("th", {}, "Leg force"), [1, 2, 3, 4, 5, 6].map((k) => h("td", { class: "num" },
        h("span", { "data-testid": `val-leg-${k}` }, "—"), h("span", { class: "unit", text: " kN" }))))),
  );
}

function showValues(root, samples) {
  const last = (name) => {
    const a = samples[name];
    return a && a.length ? a[a.length - 1] : null;
  };
  const set = (id, v) => {
    const el = root.querySelector(`[data-testid="val-${id}"]`);
    if (el) el.textContent = u.fmt(v);
  };
  u.WRENCH.forEach((w, i) => {
    const c = last(`cmd_${w}`), m = last(`meas_${w}`), d = last(`disp_${u.DOF[i]}`), k = last(`kest_${u.DOF[i]}`);
    set(`cmd-${i}`, c === null ? null : u.wrench(c, i));
    set(`meas-${i}`, m === null ? null : u.wrench(m, i));
    set(`disp-${i}`, d === null ? null : u.disp(d));
    set(`kest-${i}`, k === null ? null : u.stiff(k, i));
  });
  const legs = root.querySelector('[data-testid="leg-row"]');
  legs.hidden = !("leg_force_1" in samples); // not in every server's live stream
  for (let k = 1; k <= 6; k++) {
    const f = last(`leg_force_${k}`);
    set(`leg-${k}`, f === null ? null : u.legForce(f));
  }
}

async function viserFrame() {
  const v = await get("/api/viz").catch(() => ({ enabled: false }));
  if (!v.enabled) return h("div", { class: "muted" }, "3-D view disabled (HEXATEST_VISER_ENABLED=false)");
  const src = `${location.protocol}//${location.hostname}:${v.port}/`;
  return h("div", { class: "viser-wrap" },
    h("iframe", { src, class: "viser", title: "3-D view of the platform", "data-testid": "viser" }),
    h("a", { href: src, target: "_blank", class: "muted" }, `open the 3-D view alone (port ${v.port})`));
}

export async function page(el, runId) {
  if (runId === null) {
    const m = await get("/api/machine");
    if (m.live_run) {
      location.hash = `#/live/${m.live_run}`;
      return null;
    }
    el.append(h("h1", { text: "Live" }), h("p", {}, "No run is live. ", h("a", { href: "#/setup" }, "Set one up")), await viserFrame());
    const t = setInterval(async () => {
      const mm = await get("/api/machine").catch(() => null);
      if (mm && mm.live_run) location.hash = `#/live/${mm.live_run}`;
    }, 1000);
    return () => clearInterval(t);
  }
  const run = await get(`/api/runs/${runId}`);
  const stateEl = h("span", { class: `pill state-${run.state}`, "data-testid": "live-state" }, run.state);
  const bar = h("div", { class: "bar-fill", style: "width:0%" });
  const pct = h("span", { "data-testid": "live-percent" }, "0 %");
  const cyclesOf = (st) => {
    const f = st.fatigue;
    if (!f) return `${st.cycles_done} / ${st.cycles_target}`;
    const end = f.cycles_target ? `target ${f.cycles_target.toLocaleString()}` : `runout ${f.runout_cycles.toLocaleString()}`;
    return `${st.cycles_done.toLocaleString()} (${end})`;
  };
  // a live run's progress (a fatigue run's runout with it) is shown before the first frame
  const cycles = h("span", { "data-testid": "live-cycles" }, cyclesOf(run.progress || run));
  const trends = fatigueTrends(runId);
  const elapsed = h("span", { "data-testid": "live-elapsed" }, "—");
  const eta = h("span", { "data-testid": "live-eta" }, "—");
  const ptime = h("span", { "data-testid": "live-program-time" }, "—");
  const banner = h("div", { class: "banner", hidden: true, "data-testid": "live-banner" });
  const events = h("ol", { class: "events", "data-testid": "live-events" });
  const dof = h("select", {}, u.WRENCH.map((w) => h("option", { value: w, selected: w === "Fz" }, w)));
  const plotEl = h("div", { class: "plot" });
  const values = valuesTable();
  const limits = limitsCard(run);
  const cmd = (c) => () => post(`/api/runs/${runId}/${c}`).then(() => toast(`${c} sent`, "info"), (e) => toast(e.message, "error"));

  el.append(
    h("div", { class: "page-head" }, h("h1", { text: `Run #${runId} · ${run.profile} v${run.profile_version} · ${run.variant}` }), stateEl,
      h("button", { onclick: cmd("pause"), "data-min-role": "operator" }, "Pause"), h("button", { onclick: cmd("resume"), "data-min-role": "operator" }, "Resume"),
      h("button", { class: "danger", onclick: cmd("stop"), "data-min-role": "operator" }, "Stop"), h("button", { class: "danger", onclick: cmd("abort"), title: "drives off at once", "data-min-role": "operator" }, "Abort")),
    banner,
    h("div", { class: "progress" }, h("div", { class: "bar", "data-testid": "live-progress" }, bar),
      h("div", { class: "progress-figures" }, pct, h("span", {}, "cycles ", cycles), h("span", {}, "elapsed ", elapsed),
        h("span", {}, "ETA ", eta), h("span", {}, "program ", ptime))),
    h("div", { class: "columns live" },
      h("section", {}, values, h("div", { class: "plot-head" }, "Command vs response: ", dof), plotEl,
        trends.card, h("h2", { text: "Events" }), events, limits.card),
      h("section", {}, await viserFrame())),
  );
  const plot = chart(plotEl, { title: "", series: [{ label: "command", stroke: "#888", dash: [6, 4] }, { label: "measured", stroke: "#d62728" }], width: 620, height: 230 });
  const rolling = new Rolling(plot, 2000);
  dof.addEventListener("change", () => rolling.clear());

  function finish(state, reason) {
    stateEl.textContent = state;
    stateEl.className = `pill state-${state}`;
    const bad = state !== "finished";
    banner.hidden = false;
    banner.className = `banner ${bad ? "banner-bad" : "banner-ok"}`;
    banner.replaceChildren(h("strong", {}, `Run ${state}`), `: ${reason || "—"} `,
      h("a", { href: `#/runs/${runId}` }, "results"), " · ",
      h("a", { href: `/api/runs/${runId}/report?format=pdf`, target: "_blank", "data-testid": "live-report", "data-authed": true }, "report (PDF)"));
    if (state === "fault" || state === "aborted") alarm(`Run #${runId} ${state.toUpperCase()}: ${reason}`);
  }
  function addEvent(ev) {
    const kind = String(ev.kind || "");
    const bad = FAULTS.some((f) => kind.includes(f));
    events.prepend(h("li", { class: bad ? "event-bad" : "" }, h("code", {}, `${(ev.t ?? 0).toFixed(3)} s`), ` ${kind}: ${ev.message}`));
    while (events.children.length > 200) events.lastChild.remove();
    if (bad) {
      alarm(`Run #${runId} ${kind.toUpperCase()} at t=${(ev.t ?? 0).toFixed(3)} s: ${ev.message}`);
      banner.hidden = false;
      banner.className = "banner banner-bad";
      banner.textContent = `${kind.toUpperCase()}: ${ev.message}`;
    }
  }
  for (const ev of (await get(`/api/runs/${runId}/events?limit=200`)).slice(-50)) addEvent(ev);
  await limits.refresh();
  if (TERMINAL.includes(run.state)) {
    finish(run.state, run.end_reason);
    return null;
  }
  const limitTimer = setInterval(limits.refresh, 1000);
  alarm(null);

  // Messages only queue up here; drawing happens once per animation frame with whatever came
  // in since, so a busy page (e.g. software WebGL in the 3-D view) skips frames instead of
  // falling behind the machine.
  let pending = { status: null, samples: [] };
  let drawing = false;
  function draw() {
    drawing = false;
    const { status: st, samples } = pending;
    pending = { status: null, samples: [] };
    if (st && st.state) {
      stateEl.textContent = st.state;
      stateEl.className = `pill state-${st.state}`;
    }
    if (st && st.percent !== undefined) {
      bar.style.width = `${st.percent.toFixed(1)}%`;
      pct.textContent = `${st.percent.toFixed(1)} %`;
      cycles.textContent = cyclesOf(st);
      if (st.fatigue) trends.show(st.fatigue.channel);
      elapsed.textContent = u.duration(st.elapsed_s);
      eta.textContent = u.duration(st.eta_s);
      ptime.textContent = `${u.fmt(st.program_time_s, 2)} / ${u.fmt(st.program_duration_s, 2)} s`;
      ptime.dataset.programTime = String(st.program_time_s);
    }
    if (samples.length) {
      showValues(values, samples[samples.length - 1]);
      const i = u.WRENCH.indexOf(dof.value);
      const cat = (name, f) => samples.flatMap((s) => (s[name] || []).map(f));
      rolling.push([cat("t", (v) => v), cat(`cmd_${dof.value}`, (v) => u.wrench(v, i)), cat(`meas_${dof.value}`, (v) => u.wrench(v, i))]);
    }
  }

  // The stream reconnects by itself when it drops while the run is live (a restarted proxy, a
  // network blip, a missed ping on a starved host): the page says so and catches up.
  const streamEl = h("span", { class: "muted", "data-testid": "live-stream", "data-stream": "connecting" }, "");
  el.querySelector(".progress-figures").append(streamEl);
  const streamState = (state, text) => {
    streamEl.dataset.stream = state;
    streamEl.textContent = text;
  };
  let ws = null;
  let closed = false;
  let retry = 0;
  function connect() {
    // flow control: the server keeps at most WINDOW messages unacknowledged, so a page slower
    // than the stream gets the newest frames rather than a backlog from the socket buffers
    const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws/live?run_id=${runId}&window=${WINDOW}&token=${encodeURIComponent(token() || "")}`;
    const sock = (ws = new WebSocket(url));
    let received = 0;
    sock.onopen = async () => {
      const again = streamEl.dataset.stream === "reconnecting";
      retry = 0;
      streamState("open", "");
      if (!again) return;
      // what happened while the stream was down: the event log from the store
      const missed = await get(`/api/runs/${runId}/events?limit=200`).catch(() => null);
      if (missed) {
        events.replaceChildren();
        for (const ev of missed.slice(-50)) addEvent(ev);
      }
    };
    sock.onmessage = (e) => {
      if (++received % ACK_EVERY === 0 && sock.readyState === WebSocket.OPEN) sock.send(JSON.stringify({ type: "ack", received }));
      onMessage(e);
    };
    sock.onclose = async () => {
      if (closed || sock !== ws) return;
      streamState("reconnecting", "· live stream lost, reconnecting");
      const r = await get(`/api/runs/${runId}`).catch(() => null);
      if (closed) return;
      if (r && TERMINAL.includes(r.state)) {
        finish(r.state, r.end_reason);
        return;
      }
      const wait = Math.min(5000, 500 * 2 ** retry++);
      streamState("reconnecting", `· live stream lost, reconnecting in ${(wait / 1000).toFixed(1)} s`);
      setTimeout(() => !closed && connect(), wait);
    };
  }
  function onMessage(e) {
    const msg = JSON.parse(e.data);
    if (msg.type === "frame") {
      if (msg.status) pending.status = msg.status;
      if (msg.n > 0) pending.samples.push(msg.samples);
      if (pending.samples.length > 120) pending.samples.shift(); // a hidden tab: keep ~4 s
      if (!drawing) {
        drawing = true;
        requestAnimationFrame(draw);
      }
    } else if (msg.type === "event") addEvent(msg);
    else if (msg.type === "done") {
      closed = true;
      draw();
      finish(msg.state, msg.end_reason);
      streamState("done", "");
    }
  }
  connect();
  return () => {
    clearInterval(limitTimer);
    trends.stop();
    closed = true;
    if (ws) ws.close();
  };
}

// A fatigue run: peak/valley and stiffness of its cycles on a log cycle axis, from the cycle
// summaries (a log-spaced pick of every cycle so far), refreshed every 2 s while it runs.
const TREND_POINTS = 300;

function fatigueTrends(runId) {
  const card = h("div", { class: "trends", hidden: true, "data-testid": "live-trends" });
  let plots = null;
  let timer = null;
  let channel = null;
  async function refresh() {
    const rows = await get(`/api/runs/${runId}/cycles?channel=${channel}&spacing=log&points=${TREND_POINTS}`).catch(() => null);
    if (!rows || !rows.length) return;
    const i = u.WRENCH.indexOf(channel);
    const n = rows.map((c) => c.cycle);
    plots.load.setData([n, rows.map((c) => u.wrench(c.peak, i)), rows.map((c) => u.wrench(c.valley, i))]);
    plots.stiffness.setData([n, rows.map((c) => (c.stiffness === null ? null : c.stiffness * 1e-6))]);
    card.dataset.cycles = String(n[n.length - 1]);
  }
  function show(ch) {
    if (timer !== null) return;
    channel = ch;
    card.hidden = false;
    const loadEl = h("div", { class: "plot" });
    const stiffEl = h("div", { class: "plot" });
    const i = u.WRENCH.indexOf(ch);
    card.append(h("div", { class: "plot-head" }, `Per cycle (${ch}): peak and valley, stiffness`), loadEl, stiffEl);
    plots = {
      load: chart(loadEl, { title: "", xLabel: "cycle", xLog: true, yLabel: u.wrenchUnit(i), series: [{ label: "peak", stroke: "#d62728" }, { label: "valley", stroke: "#1f77b4" }], width: 620, height: 180 }),
      stiffness: chart(stiffEl, { title: "", xLabel: "cycle", xLog: true, yLabel: i < 3 ? "N/µm" : "N·m/µrad", series: [{ label: "stiffness", stroke: "#2ca02c" }], width: 620, height: 160 }),
    };
    refresh();
    timer = setInterval(refresh, 2000);
  }
  return { card, show, stop: () => timer !== null && clearInterval(timer) };
}
