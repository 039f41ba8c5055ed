// Thin fetch wrapper: JSON in and out; errors carry the API's detail (message, field, errors).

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
  const init = { method, headers: { Accept: "application/json", ...headers } };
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
  if (!r.ok) throw new ApiError(r.status, data && data.detail !== undefined ? data.detail : data);
  return data;
}

export const get = (path) => api(path);
export const post = (path, body) => api(path, { method: "POST", body });
export const put = (path, body) => api(path, { method: "PUT", body });
