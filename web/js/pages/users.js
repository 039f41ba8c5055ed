// Users (admin): the list, a new user, change a role, disable or enable. Users are never
// deleted (the audit trail names them); the server refuses to demote or disable the last admin.

import { ApiError, ROLES, get, patch, post, session } from "../api.js";
import { h, when } from "../dom.js";
import { toast } from "../status.js";

const roleSelect = (value, attrs = {}) =>
  h("select", attrs, ROLES.map((r) => h("option", { value: r, selected: r === value }, r)));

function failed(msg, err) {
  if (!(err instanceof ApiError)) throw err;
  msg.textContent = err.message;
  msg.className = "form-message error";
}

export async function page(el) {
  const tbody = h("tbody", {});
  const msg = h("div", { class: "form-message", "data-testid": "users-message" });

  async function change(user, body, done) {
    msg.textContent = "";
    try {
      await patch(`/api/users/${encodeURIComponent(user.username)}`, body);
      toast(`${user.username}: ${done}`, "ok");
    } catch (err) {
      failed(msg, err);
    }
    await load();
  }

  function row(u) {
    const role = roleSelect(u.role, { "data-testid": `user-role-${u.username}`, disabled: u.username === session.user?.username });
    role.addEventListener("change", () => change(u, { role: role.value }, `role ${role.value}`));
    const toggle = h("button", { class: u.active ? "danger" : "", "data-testid": `user-toggle-${u.username}`,
      onclick: () => change(u, { active: !u.active }, u.active ? "disabled" : "enabled") }, u.active ? "Disable" : "Enable");
    return h("tr", { class: u.active ? "" : "muted", "data-testid": `user-${u.username}` },
      h("td", { text: u.username }), h("td", {}, role),
      h("td", {}, h("span", { class: `pill ${u.active ? "pill-on" : "pill-off"}` }, u.active ? "active" : "disabled")),
      h("td", { text: u.created_by }), h("td", { text: when(u.created_at) }), h("td", { text: when(u.last_login_at) }),
      h("td", {}, toggle));
  }

  async function load() {
    const users = await get("/api/users?limit=500");
    tbody.replaceChildren(...users.map(row));
  }

  const name = h("input", { type: "text", name: "username", required: true, "data-testid": "new-user-name" });
  const password = h("input", { type: "password", name: "password", autocomplete: "new-password", "data-testid": "new-user-password" });
  const role = roleSelect("operator", { name: "role", "data-testid": "new-user-role" });
  const created = h("div", { class: "form-message" });

  async function create() {
    created.textContent = "";
    try {
      const u = await post("/api/users", { username: name.value.trim(), password: password.value, role: role.value });
      toast(`User ${u.username} (${u.role}) created`, "ok");
      name.value = "";
      password.value = "";
      await load();
    } catch (err) {
      failed(created, err);
    }
  }

  const field = (label, input) => h("div", { class: "field" }, h("label", { text: label }), input);
  el.append(
    h("h1", { text: "Users" }),
    h("div", { class: "columns" },
      h("section", {}, msg,
        h("table", { class: "table", "data-testid": "users" },
          h("thead", {}, h("tr", {}, ["User", "Role", "State", "Created by", "Created", "Last login", ""].map((t) => h("th", { text: t })))),
          tbody)),
      h("section", { class: "card" }, h("h2", { text: "New user" }), created,
        field("User name", name), field("Password", password), field("Role", role),
        h("p", { class: "muted", text: "At least 8 characters. Give it to the person in person; they log in with it." }),
        h("div", { class: "actions" }, h("button", { class: "primary", onclick: create, "data-testid": "create-user" }, "Create user")))),
  );
  await load();
}
