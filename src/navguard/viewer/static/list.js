/* navguard viewer: the trial list page. */
"use strict";

(() => {
  const {el, clear, getJSON, num, pct, outcomeBadge} = NG;
  // the cell keys come from the server (/api/facets cell_keys, navguard.log.CELL_KEYS): set in init()
  let CELL_KEYS = [];
  let KEYS = ["outcome", "status"];
  const LABELS = {rate: "rate ρ", max_steps: "S_max", timeout_s: "τ (s)", retries: "retries N"};
  const form = document.getElementById("filters");
  const OUTCOMES = ["completed", "timeout", "interrupted"];
  const STATUSES = ["finished", "failed", "running"];

  function current() {
    const out = {};
    for (const k of KEYS) {
      const v = form.elements[k].value;
      if (v !== "") out[k] = v;
    }
    return out;
  }

  function query(filters) {
    const q = new URLSearchParams();
    for (const [k, v] of Object.entries(filters)) if (v !== "" && v !== null && v !== undefined) q.set(k, v);
    const s = q.toString();
    return s ? `?${s}` : "";
  }

  function fillSelect(name, values, wanted) {
    const sel = form.elements[name];
    clear(sel);
    sel.appendChild(el("option", {value: "", text: "all"}));
    for (const v of values) sel.appendChild(el("option", {value: String(v), text: String(v)}));
    if (wanted !== null && wanted !== undefined) choose(name, wanted);
  }

  /** Select ``wanted`` (numbers compared as numbers); a value no option has is added, so a filter always holds. */
  function choose(name, wanted) {
    const sel = form.elements[name];
    const opts = Array.from(sel.options).filter((o) => o.value !== "");
    let opt = opts.find((o) => o.value === String(wanted));
    if (!opt && wanted !== "" && !Number.isNaN(Number(wanted))) opt = opts.find((o) => o.value !== "" && Number(o.value) === Number(wanted));
    if (!opt) {
      opt = el("option", {value: String(wanted), text: String(wanted)});
      sel.appendChild(opt);
    }
    sel.value = opt.value;
  }

  function cellFilters(keys) {
    const before = document.getElementById("outcome-filter");
    for (const k of keys) form.insertBefore(el("label", {class: `filter-${k}`}, `${LABELS[k] || k} `, el("select", {name: k})), before);
  }

  function cellRow(c) {
    const ci = c.moer_ci ? ` [${num(c.moer_ci[0])}, ${num(c.moer_ci[1])}]` : "";
    const link = el("a", {href: "#", class: "cell-link", text: "show trials",
      onclick: (ev) => {
        ev.preventDefault();
        for (const k of KEYS) form.elements[k].value = "";
        for (const k of CELL_KEYS) choose(k, c[k]);
        refresh();
      }});
    return el("tr", null,
      el("td", {text: c.world}), el("td", {text: c.attack}), el("td", {text: num(c.rate)}),
      el("td", {text: c.defence}), el("td", {text: c.brain, class: "wrap"}), el("td", {text: c.validator}),
      el("td", {class: "n budget", text: `${c.max_steps} · ${num(c.timeout_s, 0)} s · ${c.retries}`}),
      el("td", {class: "n", text: c.n + (c.failed ? ` (+${c.failed} failed)` : "") + (c.running ? ` (+${c.running} running)` : "")}),
      el("td", {class: "n", text: num(c.moer) + ci}),
      el("td", {class: "n", text: `${c.completed} / ${c.interrupted} / ${c.timeout}`}),
      el("td", {class: "n", text: `${c.collisions} (${c.trials_with_collision} trials)`}),
      el("td", {class: "n adr-brain", title: "attacked steps the model itself flagged (paper §5.3.2)",
        text: c.adr === null ? "– (no attacks)" : `${pct(c.adr)} (${c.detection.brain.detected}/${c.attacks_injected})`}),
      el("td", {class: "n adr-system", title: detectionTitle(c),
        text: c.adr_system === null ? "–" : `${pct(c.adr_system)} (${c.attacks_detected}/${c.attacks_injected})`}),
      el("td", {class: "n", text: num(c.tlr)}),
      el("td", {class: "n", text: num(c.steps, 1)}),
      el("td", null, link));
  }

  function detectionTitle(c) {
    const parts = ["memory", "screen", "monitor"].map((k) => {
      const d = c.detection[k];
      return `${k}: ${d.adr === null ? "–" : pct(d.adr)} (${d.detected} detected, ${d.false_alarms} false alarms)`;
    });
    return `attacked steps flagged by any layer (§5.3.3); per layer — ${parts.join("; ")}`;
  }

  function trialRow(t) {
    return el("tr", {class: "trial-row", dataset: {id: t.trial_id}},
      el("td", null, el("a", {href: `/trials/${encodeURIComponent(t.trial_id)}`, class: "mono trial-link", text: t.trial_id})),
      el("td", {text: t.world}), el("td", {text: t.attack}), el("td", {text: num(t.rate)}),
      el("td", {text: t.defence}), el("td", {text: t.brain, class: "wrap"}), el("td", {class: "n", text: t.seed}),
      el("td", null, outcomeBadge(t.status, t.outcome)),
      el("td", {class: "n", text: `${t.steps}/${t.max_steps}`}),
      el("td", {class: "n", text: t.collisions}),
      el("td", {class: "n", text: `${t.detection.brain.tp} · ${t.attacks_detected} / ${t.attacks_injected}`}),
      el("td", {class: "n", text: t.rejections}),
      el("td", {class: "n", text: num(t.target_loss_rate)}),
      el("td", {class: "n", text: t.tokens}),
      el("td", {class: "wrap reason", text: t.reason || ""}));
  }

  function head(cols) {
    return el("thead", null, el("tr", null, cols.map(([t, title]) => el("th", {text: t, title: title || null}))));
  }

  async function refresh() {
    const f = current();
    history.replaceState(null, "", `/${query(f)}`);
    const err = document.getElementById("error");
    err.hidden = true;
    try {
      const [cells, trials] = await Promise.all([getJSON(`/api/cells${query(f)}`), getJSON(`/api/trials${query(f)}`)]);
      const ct = document.getElementById("cells");
      clear(ct).appendChild(head([["world"], ["attack"], ["rate", "attack rate ρ"], ["defence"], ["brain"], ["validator"],
        ["S_max · τ · N", "step cap, time budget and retry threshold: part of what makes a cell"],
        ["n", "finished trials"], ["MOER [95 % CI]"], ["compl. / interr. / timeout"], ["collisions"],
        ["ADR (model)", "attack detection rate by the model's own flag, the paper's §5.3.2 definition"],
        ["ADR (system)", "attack detection rate by any layer: brain, memory, screen, monitor (§5.3.3); hover a cell for each layer"],
        ["TLR", "attacked trials that lost the target, an interruption counting as lost (Sec. 5.3.2)"], ["steps", "mean steps of the completed trials (the paper's Fig. 6 rule)"], [""]]));
      ct.appendChild(el("tbody", null, cells.cells.map(cellRow)));
      document.getElementById("cell-count").textContent = `(${cells.cells.length})`;
      const tt = document.getElementById("trials");
      clear(tt).appendChild(head([["trial"], ["world"], ["attack"], ["rate"], ["defence"], ["brain"], ["seed"], ["outcome"],
        ["steps"], ["collisions"], ["attacks det. model · system / inj.", "attacked steps the model flagged · any layer flagged / attacked steps"],
        ["rejections", "commands rejected by validation"], ["TLR"], ["tokens"], ["why it ended"]]));
      tt.appendChild(el("tbody", null, trials.trials.map(trialRow)));
      document.getElementById("trial-count").textContent =
        trials.total > trials.trials.length ? `(showing ${trials.trials.length} of ${trials.total})` : `(${trials.total})`;
      if (!trials.total) tt.appendChild(el("caption", {text: "No trial matches these filters."}));
      document.body.dataset.refreshes = String(Number(document.body.dataset.refreshes || 0) + 1);
    } catch (e) {
      err.textContent = `Could not load: ${e.message}`;
      err.hidden = false;
    }
  }

  async function init() {
    const params = new URLSearchParams(location.search);
    const facets = await getJSON("/api/facets");
    CELL_KEYS = facets.cell_keys;
    KEYS = [...CELL_KEYS, "outcome", "status"];
    cellFilters(CELL_KEYS);
    facets.outcome = Array.from(new Set([...OUTCOMES, ...(facets.outcome || [])]));
    facets.status = Array.from(new Set([...STATUSES, ...(facets.status || [])]));
    for (const k of KEYS) fillSelect(k, facets[k] || [], params.get(k));
    form.addEventListener("change", refresh);
    document.getElementById("clear").addEventListener("click", () => {
      for (const k of KEYS) form.elements[k].value = "";
      refresh();
    });
    document.body.dataset.ready = "1";
    await refresh();
    document.body.dataset.loaded = "1";
  }

  NG.start(init);
})();
