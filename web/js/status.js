// The status bar: station, machine and connection, live run and state, limits, the Stop button.
// Polled once a second; Stop (button or Esc) POSTs stop for whatever run holds the machine.

import { can, get, post, token } from "./api.js";

const $ = (id) => document.getElementById(id);
export const state = { machine: null, liveRun: null, runState: "idle" };

export function toast(text, kind = "info") {
  const t = $("toast");
  t.textContent = text;
  t.className = `toast toast-${kind}`;
  t.hidden = false;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => (t.hidden = true), 4000);
}

export function alarm(text) {
  const a = $("alarm");
  if (!text) {
    a.hidden = true;
    return;
  }
  a.textContent = text;
  a.hidden = false;
}

function showState(s) {
  const el = $("sb-state");
  el.textContent = s;
  el.className = `pill state-${s}`;
}

async function poll() {
  if (!token()) return;
  try {
    const m = await get("/api/machine");
    state.machine = m;
    $("sb-station").textContent = m.station;
    $("sb-machine").textContent = `${m.name} (${m.kind}, ${m.control_rate_hz} Hz)`;
    $("sb-conn").textContent = m.connected ? "connected" : "disconnected";
    $("sb-conn").className = `pill ${m.connected ? "pill-on" : "pill-off"}`;
    // The API does not report limit states yet: say so rather than show a green light.
    $("sb-limits").textContent = Array.isArray(m.limits)
      ? m.limits.filter((l) => l.enabled).map((l) => `${l.name}${l.tripped ? " TRIPPED" : ""}`).join(", ") || "none enabled"
      : "not reported by the machine API";
    state.liveRun = m.live_run;
    if (m.live_run) {
      $("sb-run").textContent = `#${m.live_run}`;
      $("sb-run").href = `#/live/${m.live_run}`;
      const r = await get(`/api/runs/${m.live_run}`);
      state.runState = r.state;
      showState(r.state);
    } else {
      $("sb-run").textContent = "none";
      $("sb-run").href = "#/runs";
      showState("idle");
    }
  } catch (err) {
    $("sb-conn").textContent = "console unreachable";
    $("sb-conn").className = "pill pill-off";
  }
}

export async function stopLive() {
  if (!can("operator")) {
    toast("Stop needs an operator login (this user may only watch). Use the machine's E-stop.", "error");
    return;
  }
  const m = await get("/api/machine").catch(() => state.machine);
  const id = m && m.live_run;
  if (!id) {
    toast("Stop: no run is live; the machine is idle", "info");
    return;
  }
  try {
    await post(`/api/runs/${id}/stop`);
    toast(`Stop sent to run #${id}: unloading under control`, "warn");
  } catch (err) {
    toast(`Stop of run #${id} failed: ${err.message}. Use the machine's E-stop.`, "error");
  }
  poll();
}

export function startStatusBar() {
  $("stop-button").addEventListener("click", stopLive);
  document.addEventListener("keydown", (e) => {
    if (e.key === "Escape") {
      e.preventDefault();
      stopLive();
    }
  });
  poll();
  setInterval(poll, 1000);
}
