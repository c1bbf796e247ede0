// theme.js: the high-contrast theme for reading a screen in the sun. A page
// includes it with one line (<script type="module" src="shared/theme.js"></script>):
// it adds theme.css, a "High contrast" toggle at the end of the page's
// #topbar, and remembers the choice in localStorage for every page. The
// theme itself is html.hc in theme.css.

const KEY = "comeback.theme";

function apply(on) {
  document.documentElement.classList.toggle("hc", on);
  const b = document.getElementById("theme-toggle");
  if (b) {
    b.setAttribute("aria-pressed", String(on));
    b.textContent = on ? "Normal contrast" : "High contrast";
  }
}

function start() {
  const href = new URL("theme.css", import.meta.url).href;
  if (![...document.styleSheets].some((s) => s.href === href)) {
    const link = document.createElement("link");
    link.rel = "stylesheet";
    link.href = href;
    document.head.append(link);
  }
  const b = document.createElement("button");
  b.id = "theme-toggle";
  b.type = "button";
  b.title = "high-contrast colours and large controls, for sunlight (remembered on this device)";
  b.addEventListener("click", () => {
    const on = !document.documentElement.classList.contains("hc");
    localStorage.setItem(KEY, on ? "hc" : "normal");
    apply(on);
  });
  (document.getElementById("topbar") ?? document.body).append(b);
  apply(localStorage.getItem(KEY) === "hc");
}

if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
else start();
