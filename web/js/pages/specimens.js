// Specimen entry: the lab's ID, material, geometry (entered in mm, stored in m), notes, and
// optionally the simulator model that stands in for it on the simulated machine.

import { ApiError, get, post } from "../api.js";
import { h, when } from "../dom.js";
import { toast } from "../status.js";

export async function page(el) {
  const [rows, models] = await Promise.all([get("/api/specimens"), get("/api/specimens/models")]);
  const err = {};
  const field = (name, label, input, unit) =>
    h("div", { class: "field" }, h("label", { text: label }), input, unit ? h("span", { class: "unit", text: unit }) : null,
      (err[name] = h("div", { class: "field-error" })));
  const code = h("input", { type: "text", name: "code", required: true, "data-testid": "specimen-code" });
  const material = h("input", { type: "text", name: "material" });
  const gauge = h("input", { type: "text", name: "gauge_length", inputmode: "decimal" });
  const diameter = h("input", { type: "text", name: "diameter", inputmode: "decimal" });
  const notes = h("textarea", { name: "notes", rows: 2 });
  const model = h("select", { name: "model" }, h("option", { value: "" }, "(profile's default)"),
    models.map((m) => h("option", { value: m.name }, m.name)));
  const msg = h("div", { class: "form-message" });

  async function save() {
    Object.values(err).forEach((e) => (e.textContent = ""));
    msg.textContent = "";
    const geometry = {};
    for (const [key, input, label] of [["gauge_length_m", gauge, "gauge_length"], ["diameter_m", diameter, "diameter"]]) {
      if (input.value.trim() === "") continue;
      const v = Number(input.value);
      if (!Number.isFinite(v) || v <= 0) {
        err[label].textContent = "a positive length in mm";
        return;
      }
      geometry[key] = v / 1e3;
    }
    try {
      const s = await post("/api/specimens", {
        code: code.value.trim(), material: material.value, geometry, notes: notes.value, model: model.value || null,
      });
      toast(`Specimen ${s.code} registered (#${s.id})`, "ok");
      location.hash = "#/specimens";
      page(el.replaceChildren() || el);
    } catch (e) {
      if (!(e instanceof ApiError)) throw e;
      for (const fe of e.fieldErrors) {
        const key = String(fe.field).split(".")[0];
        if (err[key]) err[key].textContent = fe.message;
      }
      msg.textContent = `Not saved: ${e.message}`;
      msg.classList.add("error");
    }
  }

  el.append(
    h("h1", { text: "Specimens" }),
    h("div", { class: "columns" },
      h("section", { class: "card" }, h("h2", { text: "New specimen" }), msg,
        field("code", "Specimen ID", code),
        field("material", "Material", material),
        field("gauge_length", "Gauge length", gauge, "mm"),
        field("diameter", "Diameter", diameter, "mm"),
        field("model", "Simulator model", model),
        field("notes", "Notes", notes),
        h("div", { class: "actions" }, h("button", { class: "primary", onclick: save, "data-testid": "save-specimen", "data-min-role": "operator" }, "Register"))),
      h("section", {}, h("h2", { text: "Registered" }),
        h("table", { class: "table" },
          h("thead", {}, h("tr", {}, ["#", "ID", "Material", "Gauge", "Model", "Created"].map((t) => h("th", { text: t })))),
          h("tbody", {}, rows.map((s) => h("tr", {},
            h("td", { text: s.id }), h("td", { text: s.code }), h("td", { text: s.material }),
            h("td", { text: s.geometry.gauge_length_m ? `${(s.geometry.gauge_length_m * 1e3).toFixed(1)} mm` : "—" }),
            h("td", { text: s.model ? s.model.name || "custom" : "—" }),
            h("td", { text: when(s.created_at) }))))))),
  );
}
