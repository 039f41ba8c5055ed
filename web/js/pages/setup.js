// Run setup: profile (and version, variant), specimen, controller, operator, pacing → Start.

import { ApiError, get, post } from "../api.js";
import { h } from "../dom.js";
import { toast } from "../status.js";

export async function page(el, preselect) {
  const [profiles, specimens, models] = await Promise.all([
    get("/api/profiles"), get("/api/specimens"), get("/api/specimens/models"),
  ]);
  const profile = h("select", { name: "profile", "data-testid": "setup-profile" },
    profiles.map((p) => h("option", { value: p.name, selected: p.name === preselect }, `${p.name} (v${p.version}) — ${p.title}`)));
  const version = h("select", { name: "version" });
  const variant = h("select", { name: "variant", "data-testid": "setup-variant" });
  const specimen = h("select", { name: "specimen_id" }, h("option", { value: "" }, "(none registered for this run)"),
    specimens.map((s) => h("option", { value: s.id }, `${s.code} ${s.material ? `(${s.material})` : ""}`)));
  const model = h("select", { name: "specimen_model" }, h("option", { value: "" }, "(profile's specimen)"),
    models.map((m) => h("option", { value: m.name }, m.name)));
  // The adaptive PID follows the RLS stiffness (the paper's) or, for specimens that yield in every
  // cycle, the unloading stiffness of each cycle (engine.stiffness.unloading).
  const CONTROLLERS = {
    adaptive: { label: "adaptive PID (estimated stiffness)", body: { kind: "adaptive" } },
    "adaptive-unloading": {
      label: "adaptive PID, unloading stiffness (cyclic plasticity)",
      body: { kind: "adaptive", estimator: { adaptation: "unloading" } },
    },
    pid: { label: "PID (fixed nominal stiffness)", body: { kind: "pid" } },
  };
  // The first option runs the profile's own controller (its `controller:`, with its gains): the
  // request then names none and the console takes the profile version's.
  const profileDefault = h("option", { value: "" });
  const controller = h("select", { name: "controller", "data-testid": "setup-controller" },
    profileDefault, Object.entries(CONTROLLERS).map(([value, c]) => h("option", { value }, c.label)));
  const controllerKey = (c) => {
    if (c?.kind === "pid") return "pid";
    return c?.estimator?.adaptation === "unloading" ? "adaptive-unloading" : "adaptive";
  };
  const operator = h("input", { type: "text", name: "operator", value: localStorage.getItem("operator") || "", "data-testid": "setup-operator" });
  const pacing = h("select", { name: "pacing", "data-testid": "setup-pacing" }, h("option", { value: "" }, "console default"),
    h("option", { value: "realtime" }, "real time"), h("option", { value: "fast" }, "as fast as possible (simulation)"));
  const msg = h("div", { class: "form-message", "data-testid": "setup-message" });

  async function fillProfile() {
    const versions = await get(`/api/profiles/${profile.value}/versions`);
    version.replaceChildren(...versions.slice().reverse().map((v, i) =>
      h("option", { value: i === 0 ? "" : v.version }, `v${v.version}${i === 0 ? " (latest)" : ""} — ${v.reason}`)));
    const p = profiles.find((x) => x.name === profile.value);
    variant.replaceChildren(...p.variants.map((v) => h("option", { value: v }, v)));
    profileDefault.textContent = `profile's: ${CONTROLLERS[controllerKey(p.controller)].label}`;
  }
  profile.addEventListener("change", fillProfile);
  await fillProfile();

  async function start() {
    msg.textContent = "";
    localStorage.setItem("operator", operator.value);
    const body = {
      profile: profile.value, variant: variant.value, operator: operator.value, start: true,
    };
    if (controller.value) body.controller = CONTROLLERS[controller.value].body;
    if (version.value) body.version = Number(version.value);
    if (specimen.value) body.specimen_id = Number(specimen.value);
    if (model.value) body.specimen_model = model.value;
    if (pacing.value) body.pacing = pacing.value;
    try {
      const run = await post("/api/runs", body);
      toast(`Run #${run.id} started`, "ok");
      location.hash = `#/live/${run.id}`;
    } catch (err) {
      if (!(err instanceof ApiError)) throw err;
      msg.textContent = `Not started: ${err.message}`;
      msg.classList.add("error");
    }
  }
  const row = (label, input) => h("div", { class: "field" }, h("label", { text: label }), input);
  el.append(
    h("h1", { text: "Run setup" }),
    h("section", { class: "card narrow" }, msg,
      row("Profile", profile), row("Version", version), row("Variant", variant),
      row("Specimen", specimen), row("Simulator specimen", model), row("Controller", controller),
      row("Operator", operator), row("Pacing", pacing),
      h("div", { class: "actions" }, h("button", { class: "primary big", onclick: start, "data-testid": "start-run", "data-min-role": "operator" }, "Start test"))),
  );
}
