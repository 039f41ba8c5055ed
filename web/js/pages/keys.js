// API keys (engineer: their own; admin: everyone's): the list, a new key (its secret is shown
// once, here, and never again), revoke. A key's role is at most its maker's.

import { ApiError, ROLES, del, get, post, session } from "../api.js";
import { h, when } from "../dom.js";
import { toast } from "../status.js";

export async function page(el) {
  const tbody = h("tbody", {});
  const msg = h("div", { class: "form-message" });
  const secret = h("div", { class: "card secret", hidden: true, "data-testid": "key-secret" });

  async function revoke(k) {
    if (!confirm(`Revoke key ${k.prefix}… (${k.name})? Clients using it stop working at once.`)) return;
    try {
      await del(`/api/keys/${k.id}`);
      toast(`Key ${k.prefix}… revoked`, "ok");
    } catch (err) {
      if (!(err instanceof ApiError)) throw err;
      toast(`Not revoked: ${err.message}`, "error");
    }
    await load();
  }

  function row(k) {
    const state = k.revoked_at ? "revoked" : k.expires_at && new Date(k.expires_at) < new Date() ? "expired" : "active";
    return h("tr", { class: state === "active" ? "" : "muted", "data-testid": `key-${k.name}` },
      h("td", { text: k.name }), h("td", {}, h("code", { text: `${k.prefix}…` })), h("td", { text: k.role }),
      h("td", { text: k.created_by }), h("td", { text: when(k.created_at) }), h("td", { text: when(k.expires_at) }),
      h("td", { text: when(k.last_used_at) }),
      h("td", {}, h("span", { class: `pill ${state === "active" ? "pill-on" : "pill-off"}`, "data-testid": "key-state" }, state)),
      h("td", {}, state === "revoked" ? null
        : h("button", { class: "danger", onclick: () => revoke(k), "data-testid": `revoke-${k.name}` }, "Revoke")));
  }

  async function load() {
    tbody.replaceChildren(...(await get("/api/keys?limit=500")).map(row));
  }

  const name = h("input", { type: "text", name: "name", required: true, placeholder: "what it is for", "data-testid": "new-key-name" });
  const mine = ROLES.indexOf(session.user?.role);
  const role = h("select", { name: "role", "data-testid": "new-key-role" },
    ROLES.slice(0, mine + 1).map((r) => h("option", { value: r, selected: r === "operator" }, r)));
  const days = h("input", { type: "number", name: "expires_in_days", min: 1, max: 3650, placeholder: "never" });

  async function create() {
    msg.textContent = "";
    secret.hidden = true;
    const body = { name: name.value.trim(), role: role.value };
    if (days.value) body.expires_in_days = Number(days.value);
    try {
      const k = await post("/api/keys", body);
      const value = h("input", { type: "text", readonly: true, value: k.key, class: "secret-value", "data-testid": "key-value" });
      secret.replaceChildren(
        h("strong", { text: `Key "${k.name}" (${k.role}): copy it now — it is not shown again.` }),
        h("div", { class: "actions" }, value,
          h("button", { onclick: () => navigator.clipboard?.writeText(k.key).then(() => toast("Copied", "ok")) }, "Copy"),
          h("button", { onclick: () => { secret.hidden = true; secret.replaceChildren(); } }, "Done")),
        h("p", { class: "muted", text: "Send it as Authorization: Bearer hx_… or X-API-Key: hx_…" }));
      secret.hidden = false;
      value.select();
      name.value = "";
      await load();
    } catch (err) {
      if (!(err instanceof ApiError)) throw err;
      msg.textContent = `Not created: ${err.message}`;
      msg.className = "form-message error";
    }
  }

  const field = (label, input, unit) =>
    h("div", { class: "field" }, h("label", { text: label }), input, unit ? h("span", { class: "unit", text: unit }) : null);
  el.append(
    h("h1", { text: "API keys" }),
    secret,
    h("div", { class: "columns" },
      h("section", {},
        h("table", { class: "table", "data-testid": "keys" },
          h("thead", {}, h("tr", {}, ["Name", "Key", "Role", "Made by", "Created", "Expires", "Last used", "State", ""].map((t) => h("th", { text: t })))),
          tbody)),
      h("section", { class: "card" }, h("h2", { text: "New key" }), msg,
        field("Name", name), field("Role (scope)", role), field("Expires after", days, "days"),
        h("div", { class: "actions" }, h("button", { class: "primary", onclick: create, "data-testid": "create-key" }, "Create key")))),
  );
  await load();
}
