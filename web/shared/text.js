// text.js: user text onto the page as text. Leaflet tooltips and popups
// take a string as HTML, so every tooltip that can hold a name someone
// typed (a zone, a map, a beacon state) gets a text node instead.

/** A <span> holding `s` as text (never parsed as HTML). */
export function textSpan(s) {
  const span = document.createElement("span");
  span.textContent = String(s);
  return span;
}

/** A <label> with a checkbox and `text` after it, built without HTML parsing. */
export function checkLabel(text, attrs = {}, className = "") {
  const lab = document.createElement("label");
  if (className) lab.className = className;
  const input = document.createElement("input");
  input.type = "checkbox";
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "checked") input.checked = Boolean(v);
    else input.setAttribute(k, String(v));
  }
  lab.append(input, ` ${text}`);
  return lab;
}
