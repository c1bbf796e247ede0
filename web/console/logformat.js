// logformat.js: a log record's fields as a person reads them: numbers with
// their unit (from the field name's suffix: _m, _s, _ms, _deg, _mps) and a
// precision that suits it, a Rust Debug struct of booleans
// ("Preconditions { a: true, b: false }") as the names that are true, and
// every other value as plain text.

const UNITS = [
  ["_ms", "ms", 1],
  ["_mps", "m/s", 2],
  ["_deg", "°", 0],
  ["_dps", "°/s", 0],
  ["_m", "m", 1],
  ["_s", "s", 1],
];
/** Fields without a suffix that are known metres or commands. */
const PLAIN = { x: ["m", 1], y: ["m", 1], speed: ["", 2], turn: ["", 2], fused_mag: ["", 2] };

function number(v, digits) {
  if (Number.isInteger(v) && digits === undefined) return String(v);
  if (digits !== undefined) return v.toFixed(digits);
  const a = Math.abs(v);
  return v.toFixed(a >= 100 ? 0 : a >= 1 ? 2 : 3);
}

/** "Name { a: true, b: false }" -> "a" (the true ones), or null when it is not such a struct. */
function boolStruct(s) {
  const m = /^([A-Za-z_][A-Za-z0-9_]*) \{ (.*) \}$/.exec(s);
  if (!m) return null;
  const pairs = m[2].split(", ").map((p) => p.split(": "));
  if (!pairs.every((p) => p.length === 2 && (p[1] === "true" || p[1] === "false"))) return null;
  const on = pairs.filter((p) => p[1] === "true").map((p) => p[0]);
  return on.length ? on.join(" + ") : "none";
}

/** [label, text] for one field. */
export function formatField(key, value) {
  if (typeof value === "number" && Number.isFinite(value)) {
    for (const [suffix, unit, digits] of UNITS) {
      if (key.endsWith(suffix)) return [key.slice(0, -suffix.length), `${number(value, digits)} ${unit}`];
    }
    const plain = PLAIN[key];
    if (plain) return [key, `${number(value, plain[1])}${plain[0] ? ` ${plain[0]}` : ""}`];
    return [key, number(value)];
  }
  if (typeof value === "string") return [key, boolStruct(value) ?? value];
  return [key, JSON.stringify(value)];
}

/** " label=value" for each field, in order. */
export function formatFields(fields) {
  return Object.entries(fields).map(([k, v]) => {
    const [label, text] = formatField(k, v);
    return ` ${label}=${text}`;
  }).join("");
}
