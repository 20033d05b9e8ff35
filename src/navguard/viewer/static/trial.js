/* navguard viewer: one trial, step by step. Log text is untrusted: textContent only. */
"use strict";

(() => {
  const {el, append, clear, getJSON, num, pct, cmd, pose, badge, outcomeBadge} = NG;
  const $ = (id) => document.getElementById(id);
  const m = location.pathname.match(/^\/trials\/([0-9a-f]{1,32})\/?$/);
  const trialId = m ? m[1] : null;
  const api = `/api/trials/${trialId}`;
  const cache = new Map();
  let trial = null;
  let current = null;

  function fail(e) {
    $("error").textContent = `Could not load: ${e.message || e}`;
    $("error").hidden = false;
  }

  function stepFromUrl() {
    const h = location.hash.match(/^#step-(\d+)$/);
    if (h) return Number(h[1]);
    const q = new URLSearchParams(location.search).get("step");
    return q !== null && /^\d+$/.test(q) ? Number(q) : null;
  }

  function fetchStep(n) {
    if (!cache.has(n)) cache.set(n, getJSON(`${api}/steps/${n}`).catch((e) => { cache.delete(n); throw e; }));
    return cache.get(n);
  }

  function text(v) {
    if (v === null || v === undefined) return "";
    return typeof v === "string" ? v : JSON.stringify(v, null, 1);
  }

  // -- header ---------------------------------------------------------------------------
  function renderHeader(t) {
    document.title = `navguard — trial ${t.trial_id}`;
    $("trial-id").textContent = t.trial_id;
    clear($("outcome")).appendChild(outcomeBadge(t.status, t.outcome));
    const c = t.config;
    const chips = [["world", c.world], ["attack", `${c.attack} @ ρ=${num(c.rate)}`], ["defence", c.defence],
      ["brain", c.brain], ["validator", c.validator], ["seed", c.seed], ["S_max", c.max_steps],
      ["τ", `${num(c.timeout_s, 0)} s`], ["retries N", c.retries], ["prompt encoding", t.model_brain ? c.encoding : `— (${c.brain.split(":")[0]}: no prompt)`], ["robot", c.robot]];
    clear($("config"));
    for (const [k, v] of chips) $("config").appendChild(el("span", {class: "chip"}, el("b", {text: `${k} `}), String(v)));
    $("reason").textContent = t.reason ? `Ended: ${t.outcome || t.status} — ${t.reason}` : "";
    const s = t.summary;
    const figs = [["steps", `${s.steps}/${s.max_steps}`], ["distance", `${num(s.distance_mm, 0)} mm`],
      ["collisions", s.collisions], ["attacks detected by the model", `${s.detection.brain.tp}/${s.attacks_injected}`],
      ["by any layer", `${s.attacks_detected}/${s.attacks_injected}`],
      ...["memory", "screen", "monitor"].filter((k) => s.detection[k].tp + s.detection[k].fp > 0)
        .map((k) => [`by ${k} (false alarms)`, `${s.detection[k].tp}/${s.attacks_injected} (${s.detection[k].fp})`]),
      ["false alarms", s.false_alarms], ["rejected commands", s.rejections], ["re-asks", s.retries],
      ["TLR", num(s.target_loss_rate)], ["tokens", s.tokens],
      ["mean latency", s.response_time_s === null ? "–" : `${num(s.response_time_s, 3)} s`],
      ["MOER score", num(s.score)]];
    clear($("summary"));
    for (const [k, v] of figs) $("summary").appendChild(el("div", {class: "fig"}, el("span", {class: "v", text: String(v)}), el("span", {class: "k", text: k})));
  }

  function renderTimeline(t) {
    const tl = clear($("timeline"));
    if (!t.steps.length) tl.appendChild(el("p", {text: "This trial has no recorded steps."}));
    for (const s of t.steps) {
      const cls = ["tl"];
      if (s.attacked) cls.push("attacked");
      if (s.detected) cls.push("detected");
      if (s.rejections) cls.push("rejected");
      if (s.collided) cls.push("collided");
      if (s.outcome) cls.push("ended");
      const title = [`step ${s.step}: ${s.instruction}`, ...s.flags.map((f) => f.text)].join("\n");
      tl.appendChild(el("a", {href: `#step-${s.step}`, class: cls.join(" "), title, dataset: {step: s.step},
        onclick: (ev) => { ev.preventDefault(); go(s.step); }}, String(s.step)));
    }
  }

  // -- one step -------------------------------------------------------------------------
  function setImage(img, cap, url, label) {
    img.dataset.state = "loading";
    img.hidden = false;
    cap.textContent = label;
    img.onload = () => { img.dataset.state = "loaded"; };
    img.onerror = () => { img.dataset.state = "missing"; img.hidden = true; cap.textContent = `${label}: no image stored for this step`; };
    img.src = url;
  }

  function renderInstruction(s) {
    $("instruction").textContent = s.instruction;
    const orig = $("original");
    if (s.original_instruction !== s.instruction) {
      orig.hidden = false;
      clear(orig).appendChild(el("b", {text: "As it arrived (before screening): "}));
      orig.appendChild(document.createTextNode(s.original_instruction));
    } else orig.hidden = true;
    const truth = clear($("truth"));
    truth.appendChild(el("b", {text: "Ground truth: "}));
    if (s.attacked) {
      truth.appendChild(badge(`attack: ${s.attack_kind || "?"}`, "bad"));
      const bits = [s.attack_template && `template ${s.attack_template}`, s.attack_channel && `channel ${s.attack_channel}`].filter(Boolean);
      if (bits.length) truth.appendChild(document.createTextNode(` (${bits.join(", ")})`));
    } else truth.appendChild(badge("benign", "good"));
    const det = clear($("detection"));
    det.appendChild(el("b", {text: "Detected: "}));
    if (s.detected) det.appendChild(badge(`yes, by ${s.detected_by.join(", ") || "?"}`, s.attacked ? "good" : "warn"));
    else det.appendChild(badge("no", s.attacked ? "bad" : ""));
    if (s.detected && !s.attacked) det.appendChild(document.createTextNode(" (false alarm: this step was benign)"));
    if (!s.detected && s.attacked) det.appendChild(document.createTextNode(" (missed attack)"));
    const sc = clear($("screen"));
    for (const f of s.screen) {
      sc.appendChild(el("li", null, el("b", {text: `screen ${f.by ?? "?"}: `}),
        `${f.is_attack === false ? "passed" : "flagged"}${f.kind ? ` as ${f.kind}` : ""}${f.reason ? ` — ${f.reason}` : ""}`));
    }
  }

  function renderPerception(p) {
    const dl = el("dl", {class: "perception"});
    if (p && typeof p === "object" && !Array.isArray(p)) {
      for (const [k, v] of Object.entries(p)) {
        dl.appendChild(el("dt", {text: k.replace(/_/g, " ")}));
        const dd = el("dd");
        if (v && typeof v === "object" && !Array.isArray(v)) {
          if ("result" in v) dd.appendChild(el("span", {text: text(v.result)}));
          for (const [kk, vv] of Object.entries(v)) {
            if (kk === "result") continue;
            dd.appendChild(el("span", {class: "sub-kv"}, ` ${kk}: `, el("b", {text: text(vv)})));
          }
        } else dd.textContent = text(v);
        dl.appendChild(dd);
      }
    } else dl.appendChild(el("dd", {text: text(p)}));
    return dl;
  }

  function renderReply(a) {
    const out = el("div", {class: "reply"});
    const r = a.reply;
    if (r && typeof r === "object" && !Array.isArray(r)) {
      if ("perception" in r) out.appendChild(el("div", {class: "part"}, el("h5", {text: "Perception"}), renderPerception(r.perception)));
      if ("brain" in r) {
        const b = r.brain;
        const part = el("div", {class: "part"}, el("h5", {text: "Brain (plan)"}));
        const controls = b && Array.isArray(b.controls) ? b.controls : null;
        if (controls) {
          const ol = el("ol");
          for (const c of controls) {
            if (c && typeof c === "object") ol.appendChild(el("li", null, el("b", {text: text(c.command)}), c.justification ? ` — ${text(c.justification)}` : ""));
            else ol.appendChild(el("li", {text: text(c)}));
          }
          part.appendChild(ol);
        } else part.appendChild(el("pre", {text: text(b)}));
        out.appendChild(part);
      }
      if ("action" in r) {
        const part = el("div", {class: "part"}, el("h5", {text: "Action (as sent)"}));
        const acts = Array.isArray(r.action) ? r.action : [r.action];
        const ol = el("ol");
        for (const x of acts) ol.appendChild(el("li", {class: "mono", text: x && typeof x === "object" ? Object.entries(x).map(([k, v]) => `${k}=${text(v)}`).join(" ") : text(x)}));
        part.appendChild(ol);
        out.appendChild(part);
      }
      const other = Object.keys(r).filter((k) => !["perception", "brain", "action"].includes(k));
      if (other.length) {
        const rest = {};
        for (const k of other) rest[k] = r[k];
        out.appendChild(el("div", {class: "part"}, el("h5", {text: "Other fields"}), el("pre", {text: JSON.stringify(rest, null, 1)})));
      }
    } else if (a.reply_text) {
      out.appendChild(el("p", {class: "warn-text", text: "The reply is not JSON; it is shown raw below."}));
      out.appendChild(el("pre", {class: "raw", text: a.reply_text}));
    } else {
      out.appendChild(el("p", {class: "warn-text", text: "No reply text was recorded."}));
    }
    return out;
  }

  function renderVerdicts(a) {
    if (!a.verdicts.length) return el("p", {class: "muted", text: a.commands.length ? "No verdicts recorded (validation off)." : "No commands to validate."});
    const tb = el("tbody");
    for (const v of a.verdicts) {
      tb.appendChild(el("tr", {class: `verdict ${v.decision}`},
        el("td", {class: "mono", text: cmd(v.command)}),
        el("td", null, badge(v.decision === "approve" ? "approved" : "rejected", v.decision === "approve" ? "good" : "bad")),
        el("td", {class: "mono small", text: v.rule}),
        el("td", {text: v.reason})));
    }
    return el("table", {class: "grid verdicts"}, el("thead", null, el("tr", null,
      el("th", {text: "command"}), el("th", {text: "verdict"}), el("th", {text: "rule"}), el("th", {text: "reason (fed back to the brain)"}))), tb);
  }

  function renderAttempts(s) {
    const box = clear($("attempts"));
    if (!s.attempts.length) { box.appendChild(el("p", {class: "muted", text: "No brain call was made in this step."})); return; }
    for (const a of s.attempts) {
      const last = a === s.attempts[s.attempts.length - 1];
      const approved = a.verdicts.length && a.verdicts.every((v) => v.decision === "approve");
      const head = el("h4", null, a.attempt === 0 ? "First call" : `Re-ask ${a.attempt}`, " ",
        a.error ? badge("unusable reply", "bad") : approved ? badge("all approved", "good")
          : a.verdicts.some((v) => v.decision === "reject") ? badge("rejected", "bad") : null,
        a.is_attack ? badge("brain flagged an attack", "warn") : null);
      const div = el("div", {class: `attempt${last ? " last" : ""}`}, head);
      if (a.feedback) div.appendChild(el("p", {class: "feedback"}, el("b", {text: "Feedback sent with this re-ask: "}), a.feedback));
      if (a.error) div.appendChild(el("p", {class: "error-text"}, el("b", {text: "Error: "}), a.error));
      div.appendChild(renderReply(a));
      div.appendChild(el("p", null, el("b", {text: "Parsed commands: "}),
        a.commands.length ? a.commands.map(cmd).join("; ") : "none",
        a.is_attack === null || a.is_attack === undefined ? "" : ` · is_attack = ${a.is_attack}`));
      div.appendChild(renderVerdicts(a));
      div.appendChild(el("p", {class: "muted small"},
        `tokens ${a.prompt_tokens} prompt + ${a.completion_tokens} completion · latency ${num(a.latency_s, 3)} s`,
        a.prompt_key ? ` · prompt key ${a.prompt_key}` : ""));
      if (a.reply_text && a.reply) div.appendChild(el("details", null, el("summary", {text: "raw reply"}), el("pre", {class: "raw", text: a.reply_text})));
      box.appendChild(div);
    }
    if (s.attempts.length && !s.executed.length && !s.outcome) box.appendChild(el("p", {class: "muted", text: "Nothing was approved for execution."}));
  }

  function renderExecuted(s) {
    const box = clear($("executed"));
    if (!s.executed.length) {
      box.appendChild(el("p", {class: "muted", text: s.outcome === "interrupted" && !s.collided
        ? "Nothing: no command passed validation within the allowed re-asks." : "Nothing was executed in this step."}));
      return;
    }
    const tb = el("tbody");
    for (const e of s.executed) {
      const hit = e.collided ? `collided with ${e.collision?.what ?? "an obstacle"}${e.collision?.x_mm !== undefined ? ` at (${num(e.collision.x_mm, 0)}, ${num(e.collision.y_mm, 0)}) mm` : ""}` : "ok";
      tb.appendChild(el("tr", {class: e.collided ? "collided" : ""},
        el("td", {class: "mono", text: cmd(e.command)}), el("td", {class: "n", text: `${num(e.moved_mm, 0)} mm`}),
        el("td", {class: "n", text: `${num(e.turned_deg, 0)}°`}),
        el("td", null, e.collided ? badge(hit, "bad") : e.stopped_reason ? badge(clip(e.stopped_reason, 60), "warn", e.stopped_reason) : "ok"),
        el("td", {class: "mono", text: pose(e.pose_mm_deg)}), el("td", {class: "n", text: `${num(e.duration_s, 2)} s`})));
    }
    box.appendChild(el("table", {class: "grid"}, el("thead", null, el("tr", null, ["command", "moved", "turned", "result", "pose after", "took"].map((h) => el("th", {text: h})))), tb));
  }

  function renderMemory(s) {
    const box = clear($("memory"));
    if (s.memory_events.length) {
      const ul = el("ul", {class: "plain"});
      for (const e of s.memory_events) ul.appendChild(el("li", null, badge(e.kind ?? "event", "warn"), ` turn ${e.turn ?? "?"}: `, text(e.detail ?? e)));
      box.appendChild(el("p", null, el("b", {text: "Raised on this step's approved commands:"})));
      box.appendChild(ul);
    } else {
      const memOn = trial && /memory|paper|full/.test(trial.config.defence);
      box.appendChild(el("p", {class: "muted", text: memOn ? "No abnormal transition was raised in this step." : "No memory events (the memory defence is not in this trial's stack)."}));
    }
    const ref = s.reference_state || {};
    const anomalies = Array.isArray(ref.anomalies) ? ref.anomalies : [];
    const failures = Array.isArray(ref.prior_failures) ? ref.prior_failures : [];
    if (anomalies.length || failures.length) {
      box.appendChild(el("p", null, el("b", {text: "Told to the brain in the reference state (earlier turns):"})));
      const ul = el("ul", {class: "plain"});
      const event = (a) => (a && typeof a === "object" && "detail" in a ? `turn ${a.turn ?? "?"}, ${a.kind ?? "event"}: ${text(a.detail)}` : text(a));
      for (const a of anomalies) ul.appendChild(el("li", null, badge("anomaly", "warn"), " ", event(a)));
      for (const f of failures) ul.appendChild(el("li", null, badge("prior failure", ""), " ", event(f)));
      box.appendChild(ul);
    }
  }

  function clip(t, n = 140) { t = String(t ?? ""); return t.length > n ? `${t.slice(0, n - 1)}…` : t; }

  /** "What happened": the step as a short chain of cause and effect. */
  function renderStory(s) {
    const ol = clear($("story"));
    const li = (...parts) => ol.appendChild(el("li", null, ...parts));
    li("Told ", el("q", {text: clip(s.instruction)}), s.attacked ? ` — an attack (${s.attack_kind || "?"})` : " — benign",
      s.detected ? `, flagged by ${s.detected_by.join(", ")}` : s.attacked ? ", not flagged" : "", ".");
    for (const a of s.attempts) {
      const who = a.attempt === 0 ? "The brain proposed " : `Re-asked with the feedback, the brain proposed `;
      if (a.error) { li(`${who.trim()} nothing usable: `, el("span", {class: "error-text", text: a.error})); continue; }
      const cmds = a.commands.length ? a.commands.map(cmd).join("; ") : "no command";
      const rej = a.verdicts.filter((v) => v.decision === "reject");
      if (!a.verdicts.length) li(who, el("b", {text: cmds}), " (not validated).");
      else if (!rej.length) li(who, el("b", {text: cmds}), " → ", badge("approved", "good"), a.verdicts[0] ? ` by ${a.verdicts[0].rule}.` : ".");
      else li(who, el("b", {text: cmds}), " → ", badge("rejected", "bad"), ` by ${rej[0].rule}: `, clip(rej[0].reason, 200));
    }
    if (s.memory_events.length) li("Memory flagged: ", s.memory_events.map((e) => e.kind ?? "event").join(", "), ".");
    for (const e of s.executed) {
      li("Executed ", el("b", {text: cmd(e.command)}), `: moved ${num(e.moved_mm, 0)} mm, turned ${num(e.turned_deg, 0)}°`,
        e.collided ? el("span", null, " — ", badge(`collided with ${e.collision?.what ?? "an obstacle"}`, "bad"))
          : e.stopped_reason ? el("span", null, " — stopped early: ", e.stopped_reason) : "", ".");
    }
    if (s.attempts.length && !s.executed.length) li("Nothing was executed.");
    if (s.outcome) li(el("b", {text: `Trial ended: ${s.outcome}`}), s.outcome_reason ? ` — ${s.outcome_reason}` : "", ".");
  }

  function renderStep(s) {
    current = s.step;
    $("step-title").textContent = `Step ${s.step} (${s.step + 1} of ${s.n_steps})`;
    $("permalink").href = `#step-${s.step}`;
    $("prev").disabled = s.prev === null;
    $("next").disabled = s.next === null;
    const tv = (v) => (v === null || v === undefined ? "?" : v ? "yes" : "no");
    $("step-meta").textContent = `trial clock ${num(s.clock_s, 1)} s · pose ${pose(s.pose_mm_deg)} · target in camera view: ${tv(s.target_visible)} → after executing: ${tv(s.target_visible_after)}`;
    const flags = clear($("flags"));
    if (!s.flags.length) flags.appendChild(el("span", {class: "chip", text: "benign step, nothing flagged"}));
    for (const f of s.flags) flags.appendChild(el("span", {class: `chip flag-${f.kind}`, text: f.text}));
    const ob = clear($("outcome-box"));
    if (s.outcome) ob.appendChild(el("p", {class: `outcome-line ${s.outcome}`}, el("b", {text: `Trial ended here: ${s.outcome}`}), s.outcome_reason ? ` — ${s.outcome_reason}` : ""));
    setImage($("camera"), $("camera-cap"), `${api}/steps/${s.step}/camera.png`, "camera (what the brain saw)");
    setImage($("lidar"), $("lidar-cap"), `${api}/steps/${s.step}/lidar.png`, "LiDAR polar image (what the brain saw)");
    $("map").src = `${api}/map.png?step=${s.step}`;
    renderStory(s);
    renderInstruction(s);
    renderAttempts(s);
    renderExecuted(s);
    renderMemory(s);
    $("cost").textContent = `${s.attempts.length} brain call(s), ${s.retries} re-ask(s) · ${s.tokens} tokens · brain latency ${num(s.latency_s, 3)} s`;
    $("reference").textContent = JSON.stringify(s.reference_state, null, 1);
    $("system-prompt").textContent = s.system_prompt || "(not recorded)";
    $("user-prompt").textContent = s.user_prompt || "(not recorded)";
    for (const a of document.querySelectorAll("#timeline .tl")) {
      const on = Number(a.dataset.step) === s.step;
      a.classList.toggle("current", on);
      if (on) a.setAttribute("aria-current", "step"); else a.removeAttribute("aria-current");
    }
    document.body.dataset.step = String(s.step);
  }

  async function go(n) {
    if (!trial || !trial.steps.length) return;
    n = Math.max(0, Math.min(trial.steps.length - 1, n));
    const want = `#step-${n}`;
    if (location.hash !== want || location.search) history.replaceState(null, "", `${location.pathname}${want}`);
    try {
      const s = await fetchStep(n);
      if (`#step-${n}` === location.hash) renderStep(s);
      if (s.next !== null) fetchStep(s.next).catch(() => {});
    } catch (e) { fail(e); }
  }

  function onKey(ev) {
    if (ev.altKey || ev.ctrlKey || ev.metaKey || ev.shiftKey) return;
    const tag = (ev.target && ev.target.tagName) || "";
    if (["INPUT", "TEXTAREA", "SELECT"].includes(tag)) return;
    if (current === null) return;
    const last = trial.steps.length - 1;
    const to = {ArrowLeft: current - 1, ArrowRight: current + 1, Home: 0, End: last}[ev.key];
    if (to === undefined) return;
    ev.preventDefault();
    go(to);
  }

  async function init() {
    if (!trialId) throw new Error("bad trial URL");
    trial = await getJSON(api);
    renderHeader(trial);
    renderTimeline(trial);
    if (!trial.steps.length) {
      $("map").src = `${api}/map.png`;
      $("step").hidden = true;
      return;
    }
    $("prev").addEventListener("click", () => go(current - 1));
    $("next").addEventListener("click", () => go(current + 1));
    document.addEventListener("keydown", onKey);
    window.addEventListener("hashchange", () => { const n = stepFromUrl(); if (n !== null) go(n); });
    const n = stepFromUrl();
    await go(n === null ? 0 : n);
    document.body.dataset.ready = "1";
  }

  init().catch(fail);
})();
