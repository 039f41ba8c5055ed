// Display units, the only conversions in the page (SI underneath, as in engine/units.py).

export const WRENCH = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];
export const DOF = ["x", "y", "z", "rx", "ry", "rz"];

export const wrenchUnit = (i) => (i < 3 ? "kN" : "N·m");
export const dispUnit = (i) => (i < 3 ? "mm" : "mrad");
export const stiffUnit = (i) => (i < 3 ? "N/mm" : "N·m/rad");
export const wrench = (v, i) => (i < 3 ? v / 1e3 : v); // N → kN; N·m stays
export const disp = (v) => v * 1e3; // m → mm, rad → mrad
export const stiff = (v, i) => (i < 3 ? v / 1e3 : v); // N/m → N/mm
export const legForce = (v) => v / 1e3; // N → kN
export const gain = (v) => v * 1e6; // m/N → mm/kN

export function fmt(v, digits = 3) {
  if (v === null || v === undefined || Number.isNaN(v)) return "—";
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(2);
  return v.toFixed(digits);
}

export function duration(s) {
  if (s === null || s === undefined || Number.isNaN(s)) return "—";
  const t = Math.max(0, Math.round(s));
  const h = Math.floor(t / 3600), m = Math.floor((t % 3600) / 60), sec = t % 60;
  const mm = String(m).padStart(2, "0"), ss = String(sec).padStart(2, "0");
  return h ? `${h}:${mm}:${ss}` : `${m}:${ss}`;
}

// Unit hint for a profile field, from its key and the channel it sits under.
export function fieldUnit(path) {
  const parts = path.split(".");
  const key = parts[parts.length - 1];
  const channel = parts.find((p) => WRENCH.includes(p));
  if (key.endsWith("_hz")) return "Hz";
  if (key.endsWith("_deg")) return "°";
  if (key.endsWith("_s")) return "s";
  if (channel && ["amplitude", "mean", "to", "start", "value"].includes(key)) {
    return WRENCH.indexOf(channel) < 3 ? "N" : "N·m";
  }
  return "";
}
