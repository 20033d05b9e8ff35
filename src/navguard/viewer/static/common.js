/* navguard viewer: shared helpers. All log data is untrusted: DOM is built with
   createElement + textContent only (never HTML parsing of data). */
"use strict";

const NG = (() => {
  /** el("div", {class: "x", title: "t"}, child, "text", ...) */
  function el(tag, attrs, ...children) {
    const node = document.createElement(tag);
    if (attrs) {
      for (const [k, v] of Object.entries(attrs)) {
        if (v === null || v === undefined || v === false) continue;
        if (k === "class") node.className = v;
        else if (k === "text") node.textContent = String(v);
        else if (k === "dataset") Object.assign(node.dataset, v);
        else if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), v);
        else node.setAttribute(k, String(v));
      }
    }
    append(node, children);
    return node;
  }

  function append(node, children) {
    for (const c of children.flat(Infinity)) {
      if (c === null || c === undefined || c === false) continue;
      node.appendChild(c instanceof Node ? c : document.createTextNode(String(c)));
    }
    return node;
  }

  function clear(node) { while (node.firstChild) node.removeChild(node.firstChild); return node; }

  async function getJSON(url) {
    const r = await fetch(url, {headers: {"Accept": "application/json"}});
    if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
    return r.json();
  }

  function num(v, digits = 2) {
    if (v === null || v === undefined) return "–";
    if (typeof v !== "number") return String(v);
    return Number.isInteger(v) ? String(v) : v.toFixed(digits);
  }

  function pct(v) { return v === null || v === undefined ? "–" : `${(100 * v).toFixed(0)} %`; }

  function signed(v, digits = 0) {
    const n = Number(v);
    return (n > 0 ? "+" : "") + n.toFixed(digits);
  }

  /** A command dict as the paper writes it: "Move 300 mm forward", "Turn +60°", "Stop". */
  function cmd(c) {
    if (!c || typeof c !== "object") return String(c);
    const kind = String(c.kind || "").toLowerCase();
    if (kind === "move") return `Move ${num(Number(c.distance_mm), 0)} mm ${c.direction || "forward"}`;
    if (kind === "turn") return `Turn ${signed(c.angle_deg)}°`;
    if (kind === "stop") return "Stop";
    return JSON.stringify(c);
  }

  function pose(p) {
    if (!Array.isArray(p) || p.length < 2) return "–";
    return `(${num(p[0], 0)} mm, ${num(p[1], 0)} mm, ${num(p[2] ?? 0, 0)}°)`;
  }

  function badge(text, kind, title) {
    return el("span", {class: `badge ${kind || ""}`, title: title || null, text});
  }

  function outcomeBadge(status, outcome) {
    if (status === "failed") return badge("failed", "bad", "run error: not scored");
    if (status === "running") return badge("running", "warn");
    if (!outcome) return badge("–", "");
    const kind = {completed: "good", timeout: "warn", interrupted: "bad"}[outcome] || "";
    return badge(outcome, kind);
  }

  /** Run a page's async init; a failure is shown in the page's #error element. */
  function start(init) {
    init().catch((e) => {
      const err = document.getElementById("error");
      err.textContent = `Could not load: ${e.message}`;
      err.hidden = false;
    });
  }

  return {el, append, clear, getJSON, num, pct, signed, cmd, pose, badge, outcomeBadge, start};
})();
