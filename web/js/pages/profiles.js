// Profiles: list, view (any version), edit as a form or as JSON, version history.

import { ApiError, get, post, put } from "../api.js";
import { h, when } from "../dom.js";
import { readForm, renderForm, showErrors } from "../form.js";
import { toast } from "../status.js";

export async function list(el) {
  const rows = await get("/api/profiles");
  el.append(
    h("div", { class: "page-head" }, h("h1", { text: "Profiles" }),
      h("a", { class: "button", href: "#/profiles/new", "data-testid": "new-profile", "data-min-role": "engineer" }, "New profile")),
    h("table", { class: "table", "data-testid": "profiles" },
      h("thead", {}, h("tr", {}, ["Name", "Title", "Version", "Variants", "Duration", "Updated", ""].map((t) => h("th", { text: t })))),
      h("tbody", {}, rows.map((p) => h("tr", {},
        h("td", {}, h("a", { href: `#/profiles/${p.name}` }, p.name), p.builtin ? h("span", { class: "tag" }, "built-in") : null),
        h("td", { text: p.title }),
        h("td", { text: `v${p.version}` }),
        h("td", { text: p.variants.join(", ") }),
        h("td", { text: `${p.duration_s} s` }),
        h("td", { text: when(p.updated_at) }),
        h("td", {}, h("a", { href: `#/setup?profile=${p.name}`, "data-min-role": "operator" }, "Run…")),
      )))),
  );
}

export async function view(el, name, version) {
  const path = version ? `/api/profiles/${name}/versions/${version}` : `/api/profiles/${name}`;
  const [p, versions] = await Promise.all([get(path), get(`/api/profiles/${name}/versions`)]);
  el.append(
    h("div", { class: "page-head" },
      h("h1", { text: `${p.name} · v${p.version}` }),
      h("a", { class: "button", href: `#/profiles/${name}/edit`, "data-min-role": "engineer" }, "Edit (new version)"),
      h("a", { class: "button", href: `#/setup?profile=${name}`, "data-min-role": "operator" }, "Run…")),
    h("p", { class: "muted", text: p.title }),
    h("div", { class: "columns" },
      h("section", {}, h("h2", { text: "Document" }), renderForm(p.document, { readOnly: true })),
      h("section", {}, h("h2", { text: "Version history" }),
        h("table", { class: "table", "data-testid": "versions" },
          h("thead", {}, h("tr", {}, ["Version", "When", "Author", "Reason"].map((t) => h("th", { text: t })))),
          h("tbody", {}, versions.map((v) => h("tr", { class: v.version === p.version ? "current" : "" },
            h("td", {}, h("a", { href: `#/profiles/${name}/v/${v.version}` }, `v${v.version}`)),
            h("td", { text: when(v.created_at) }),
            h("td", { text: v.author }),
            h("td", { text: v.reason }))))))),
  );
}

const TEMPLATE = {
  name: "new-profile",
  title: "",
  description: "",
  duration_s: 2.0,
  specimen: "paper-steel",
  default_variant: "sine",
  variants: {
    sine: {
      description: "",
      channels: { Fz: [{ waveform: "sine", amplitude: 10000.0, frequency_hz: 2.5, mean: 0.0, phase_deg: 0.0 }] },
    },
  },
};

export async function edit(el, name) {
  let doc = name ? (await get(`/api/profiles/${name}`)).document : structuredClone(TEMPLATE);
  let mode = "form";
  const msg = h("div", { class: "form-message", "data-testid": "form-message" });
  const body = h("div", {});
  const json = h("textarea", { class: "json-editor", rows: 28, spellcheck: "false", "data-testid": "json-editor" });
  const reason = h("input", { type: "text", placeholder: "reason for this version (audit trail)", "data-testid": "reason" });
  let form = null;

  const current = () => (mode === "form" ? readForm(form, doc) : JSON.parse(json.value));
  function showForm() {
    form = renderForm(doc);
    body.replaceChildren(form);
  }
  function switchTo(next) {
    try {
      doc = current();
    } catch (err) {
      msg.textContent = `JSON: ${err.message}`;
      return;
    }
    mode = next;
    if (mode === "form") showForm();
    else {
      json.value = JSON.stringify(doc, null, 2);
      body.replaceChildren(json);
    }
  }
  async function save() {
    msg.textContent = "";
    msg.className = "form-message";
    let document;
    try {
      document = current();
    } catch (err) {
      msg.textContent = `JSON: ${err.message}`;
      msg.classList.add("error");
      return;
    }
    try {
      const saved = name
        ? await put(`/api/profiles/${name}`, { document, reason: reason.value })
        : await post("/api/profiles", { document, reason: reason.value || "created in the console" });
      toast(`Saved ${saved.name} v${saved.version}`, "ok");
      location.hash = `#/profiles/${saved.name}`;
    } catch (err) {
      if (!(err instanceof ApiError)) throw err;
      doc = document;
      if (mode === "json") switchTo("form");
      const unplaced = showErrors(form, doc, err.fieldErrors);
      msg.classList.add("error");
      msg.textContent = `Not saved: ${err.message}`;
      if (unplaced.length) msg.textContent += ` (${unplaced.map((e) => `${e.field}: ${e.message}`).join("; ")})`;
      const first = form.querySelector(".invalid");
      if (first) first.scrollIntoView({ block: "center" });
    }
  }
  showForm();
  el.append(
    h("div", { class: "page-head" }, h("h1", { text: name ? `Edit ${name}` : "New profile" }),
      h("button", { type: "button", onclick: () => switchTo("form") }, "Form"),
      h("button", { type: "button", onclick: () => switchTo("json"), "data-testid": "json-mode" }, "JSON")),
    h("p", { class: "muted", text: "Values are SI (N, N·m, s, Hz); the machine limits are checked on save." }),
    msg, body,
    h("div", { class: "actions" }, reason,
      h("button", { type: "button", class: "primary", onclick: save, "data-testid": "save-profile", "data-min-role": "engineer" }, "Save")),
  );
}
