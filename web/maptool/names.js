// names.js: the file names the ground station accepts for maps
// (backend api/names.rs: [A-Za-z0-9_-]{1,64}), checked before asking, and
// a suggestion made from a free-text title.

export const NAME_RE = /^[A-Za-z0-9_-]{1,64}$/;

export function validName(name) {
  return NAME_RE.test(name);
}

/** "White Lake, NV (detour)" -> "white_lake_nv_detour". */
export function suggestName(title) {
  const s = title.toLowerCase().replace(/[^a-z0-9_-]+/g, "_").replace(/^_+|_+$/g, "").slice(0, 64);
  return s || "map";
}
