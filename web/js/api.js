// Thin fetch wrapper: JSON in and out; errors carry the API's detail (message, field, errors).
// The login token lives in sessionStorage (this tab only, gone when it closes) and goes out as
// an Authorization header; a 401 asks the page to log in again (the "auth-required" event).

const TOKEN_KEY = "hexatest.token";
export const ROLES = ["viewer", "operator", "engineer", "admin"];
export const session = { user: null };

export const token = () => sessionStorage.getItem(TOKEN_KEY);
const authHeaders = () => (token() ? { Authorization: `Bearer ${token()}` } : {});

export function can(role) {
  return !!session.user && ROLES.indexOf(session.user.role) >= ROLES.indexOf(role);
}

export class ApiError extends Error {
  constructor(status, detail) {
    super(ApiError.text(detail) || `HTTP ${status}`);
    this.status = status;
    this.detail = detail;
  }

  static text(detail) {
    if (!detail) return "";
    if (typeof detail === "string") return detail;
    if (Array.isArray(detail)) return detail.map((e) => `${(e.loc || []).join(".")}: ${e.msg}`).join("; ");
    return detail.message || JSON.stringify(detail);
  }

  // [{field, message}] from either error form: the service's {detail: {errors}} or FastAPI's list.
  get fieldErrors() {
    const d = this.detail;
    if (Array.isArray(d)) {
      return d.map((e) => ({ field: (e.loc || []).filter((p) => p !== "body").join("."), message: e.msg }));
    }
    if (d && Array.isArray(d.errors) && d.errors.length) return d.errors;
    if (d && d.field) return [{ field: d.field, message: d.message }];
    return [];
  }
}

export async function api(path, { method = "GET", body, headers = {} } = {}) {
  const init = { method, headers: { Accept: "application/json", ...authHeaders(), ...headers } };
  if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers["Content-Type"] = "application/json";
  }
  const r = await fetch(path, init);
  if (r.status === 204) return null;
  const text = await r.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = text;
  }
  if (r.status === 401 && path !== "/api/auth/login") window.dispatchEvent(new Event("auth-required"));
  if (!r.ok) throw new ApiError(r.status, data && data.detail !== undefined ? data.detail : data);
  return data;
}

export const get = (path) => api(path);
export const post = (path, body) => api(path, { method: "POST", body });
export const put = (path, body) => api(path, { method: "PUT", body });
export const patch = (path, body) => api(path, { method: "PATCH", body });
export const del = (path) => api(path, { method: "DELETE" });

export async function login(username, password) {
  const t = await post("/api/auth/login", { username, password });
  sessionStorage.setItem(TOKEN_KEY, t.access_token);
  session.user = t.user;
  return t.user;
}

export async function whoami() {
  if (!token()) return null;
  try {
    session.user = await get("/api/auth/me");
  } catch {
    sessionStorage.removeItem(TOKEN_KEY);
    session.user = null;
  }
  return session.user;
}

export async function logout() {
  try {
    await post("/api/auth/logout");
  } finally {
    sessionStorage.removeItem(TOKEN_KEY);
    session.user = null;
  }
}

// A download or report behind the token: fetched with the header, then opened or saved.
export async function openAuthed(path, { download = false } = {}) {
  const r = await fetch(path, { headers: authHeaders() });
  if (!r.ok) {
    const text = await r.text();
    let detail = text;
    try { detail = JSON.parse(text).detail; } catch { /* not JSON */ }
    throw new ApiError(r.status, detail);
  }
  const url = URL.createObjectURL(await r.blob());
  if (download) {
    const a = document.createElement("a");
    a.href = url;
    a.download = (r.headers.get("content-disposition") || "").match(/filename="([^"]+)"/)?.[1] || "download";
    a.click();
  } else {
    window.open(url, "_blank");
  }
  setTimeout(() => URL.revokeObjectURL(url), 60_000);
}
