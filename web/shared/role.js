// role.js: what the caller may do. A viewer's token watches and may press
// the E-STOP; everything else that changes something is the operator's.
// The pages hide the controls a viewer cannot use (the server refuses
// them with 403 all the same).

import { get } from "./api.js";

/** Asks the server for the caller's role; for a viewer, hides `ids`. */
export async function applyRole(ids) {
  let role = "operator";
  try {
    ({ role } = await get("session"));
  } catch {
    return null;
  }
  document.body.dataset.role = role;
  if (role === "viewer") {
    for (const id of ids) {
      const el = document.getElementById(id);
      if (el) el.hidden = true;
    }
  }
  return role;
}
