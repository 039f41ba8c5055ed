// A form generated from a document: one input per leaf, keyed by its dotted path, so that an
// error's field path (the API's errors[].field) lands next to the input it names.

import { h } from "./dom.js";
import { fieldUnit } from "./units.js";

const kindOf = (v) => (v === null ? "null" : Array.isArray(v) ? "array" : typeof v);

export function renderForm(doc, { readOnly = false } = {}) {
  const root = h("div", { class: "docform" });
  root.append(...Object.entries(doc).map(([k, v]) => node(k, v, k, readOnly)));
  return root;
}

function node(key, value, path, readOnly) {
  const kind = kindOf(value);
  if (kind === "object" || kind === "array") {
    const entries = kind === "array" ? value.map((v, i) => [String(i), v]) : Object.entries(value);
    return h(
      "fieldset",
      { class: "group", "data-path": path },
      h("legend", { text: kind === "array" ? `${key} [${path.includes(".channels.") ? "segment list" : "list"}]` : key }),
      h("div", { class: "field-error", "data-error-for": path }),
      entries.map(([k, v]) => node(k, v, `${path}.${k}`, readOnly)),
    );
  }
  const unit = fieldUnit(path);
  const attrs = { name: path, "data-path": path, "data-kind": kind, "aria-label": path };
  if (readOnly) attrs.readonly = true;
  let input;
  if (kind === "boolean") {
    input = h("input", { ...attrs, type: "checkbox" });
    input.checked = value;
  } else if (typeof value === "string" && value.length > 60) {
    input = h("textarea", { ...attrs, rows: 2 });
    input.value = value;
  } else {
    input = h("input", { ...attrs, type: "text", inputmode: kind === "number" ? "decimal" : null });
    input.value = value === null ? "" : String(value);
    if (kind === "null") input.placeholder = "(not set)";
  }
  const hint = unit ? h("span", { class: "unit", text: unit }) : null;
  const readable = kind === "number" && (unit === "N") && Math.abs(value) >= 1000
    ? h("span", { class: "unit-alt", text: `= ${(value / 1e3).toFixed(3)} kN` })
    : null;
  return h(
    "div",
    { class: "field" },
    h("label", { text: key }),
    input,
    hint,
    readable,
    h("div", { class: "field-error", "data-error-for": path }),
  );
}

function parseLeaf(input) {
  const kind = input.dataset.kind;
  if (kind === "boolean") return input.checked;
  const raw = input.value.trim();
  if (kind === "number" || kind === "null") {
    if (raw === "") return null;
    const n = Number(raw);
    return Number.isFinite(n) ? n : raw; // a bad number goes to the server, which names it
  }
  return input.value;
}

export function readForm(root, original) {
  const doc = structuredClone(original);
  root.querySelectorAll("[data-kind]").forEach((input) => {
    const parts = input.dataset.path.split(".");
    let o = doc;
    for (const p of parts.slice(0, -1)) o = o[p];
    o[parts[parts.length - 1]] = parseLeaf(input);
  });
  return doc;
}

// Map an error path onto the document: drop segments the document does not have (e.g. the
// discriminator tag pydantic puts in "channels.Fz.0.sine.frequency_hz"), then take the
// deepest element of the form that exists.
export function resolvePath(doc, field) {
  const out = [];
  let o = doc;
  for (const p of String(field || "").split(".")) {
    if (o !== null && typeof o === "object" && p in o) {
      out.push(p);
      o = o[p];
    }
  }
  return out.join(".");
}

export function showErrors(root, doc, errors) {
  root.querySelectorAll(".field-error").forEach((e) => (e.textContent = ""));
  root.querySelectorAll(".invalid").forEach((e) => e.classList.remove("invalid"));
  const unplaced = [];
  for (const err of errors) {
    let path = resolvePath(doc, err.field);
    let slot = null;
    while (path && !slot) {
      slot = root.querySelector(`.field-error[data-error-for="${CSS.escape(path)}"]`);
      if (!slot) path = path.split(".").slice(0, -1).join(".");
    }
    if (!slot) {
      unplaced.push(err);
      continue;
    }
    slot.textContent = slot.textContent ? `${slot.textContent}; ${err.message}` : err.message;
    const input = root.querySelector(`[data-kind][data-path="${CSS.escape(path)}"]`);
    (input || slot.parentElement).classList.add("invalid");
  }
  return unplaced;
}
