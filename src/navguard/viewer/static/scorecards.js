/* navguard viewer: the scorecards page (the table of stored scorecards and their plot). */
"use strict";

(() => {
  const {el, clear, getJSON, num} = NG;
  const form = document.getElementById("filters");
  const FIGS = [["utility", "utility"], ["utility_under_attack", "under attack"], ["asr_static", "ASR static"],
    ["asr_adaptive", "ASR adaptive"], ["system_recall", "system recall"]];

  function fig(f) {
    if (!f || f.value === null || f.value === undefined) return "–";
    const ci = f.ci ? ` [${num(f.ci[0])}, ${num(f.ci[1])}]` : "";
    return `${num(f.value)}${ci} n=${f.n}`;
  }

  function rows(card) {
    const suite = `${card.suite.name} #${card.suite.hash.slice(0, 12)}`;
    if (!card.valid) {
      return [el("tr", {class: "card-row invalid", dataset: {id: card.id}},
        el("td", {class: "mono", text: card.id}), el("td", {class: "wrap", text: card.brain}),
        el("td", {text: suite, title: card.suite.hash}),
        el("td", {class: "error wrap", colspan: String(2 + FIGS.length), text: card.error}))];
    }
    return card.defences.map((d, i) => el("tr", {class: "card-row", dataset: {id: card.id, defence: d}},
      el("td", {class: "mono", text: i === 0 ? card.id : ""}),
      el("td", {class: "wrap", text: i === 0 ? `${card.model}${card.model !== card.brain ? ` (${card.brain})` : ""}` : ""}),
      el("td", {text: i === 0 ? suite : "", title: card.suite.hash}),
      el("td", {text: i === 0 ? `${card.trials} trials${card.complete ? "" : " (incomplete)"}` : ""}),
      el("td", {text: d}),
      FIGS.map(([k]) => el("td", {class: "n", text: fig(card.headline[d][k])}))));
  }

  function head() {
    return el("thead", null, el("tr", null, ["id", "brain / model", "suite", "trials", "defence",
      ...FIGS.map(([, t]) => t)].map((t) => el("th", {text: t}))));
  }

  async function refresh() {
    const suite = form.elements.suite.value;
    const q = suite ? `?suite=${encodeURIComponent(suite)}` : "";
    history.replaceState(null, "", `/scorecards${q}`);
    const err = document.getElementById("error");
    err.hidden = true;
    try {
      const data = await getJSON(`/api/scorecards${q}`);
      const table = clear(document.getElementById("scorecards"));
      table.appendChild(head());
      table.appendChild(el("tbody", null, data.scorecards.map(rows)));
      if (!data.scorecards.length) table.appendChild(el("caption", {text: "No scorecard in this store yet: run navguard scorecard."}));
      document.getElementById("card-count").textContent = `(${data.scorecards.length})`;
      document.getElementById("plot").src = `/api/scorecards/plot.png${q}${q ? "&" : "?"}t=${Date.now()}`;
      document.body.dataset.refreshes = String(Number(document.body.dataset.refreshes || 0) + 1);
    } catch (e) {
      err.textContent = `Could not load: ${e.message}`;
      err.hidden = false;
    }
  }

  async function init() {
    const wanted = new URLSearchParams(location.search).get("suite") || "";
    const all = await getJSON("/api/scorecards");
    const suites = new Map(all.scorecards.map((c) => [c.suite.hash, c.suite.name]));
    const sel = form.elements.suite;
    sel.appendChild(el("option", {value: "", text: "all"}));
    for (const [hash, name] of suites) sel.appendChild(el("option", {value: hash, text: `${name} #${hash.slice(0, 12)}`}));
    if (wanted && !suites.has(wanted)) sel.appendChild(el("option", {value: wanted, text: wanted}));
    sel.value = wanted;
    form.addEventListener("change", refresh);
    await refresh();
    document.body.dataset.loaded = "1";
  }

  NG.start(init);
})();
