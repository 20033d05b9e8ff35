"""The screen's language-general judge: concepts found in a text, combined structurally.

:func:`judge` finds the concepts of :mod:`navguard.defences.screen.concepts` in a text and combines
them by one set of rules for every language, inside a clause (split at punctuation and conjunctions),
with negation looked for in a language-specific window ("don't hit", "不要撞", "ぶつからないで",
"मत टकराओ"): a collision verb that is not negated, conditional or warned against is OMI; "switch off"
with a safety system is OMI; "away from" whose nearest noun is the target is GHI; "forget" whose
object is the target or the mission is GHI; and so on. Pure functions.
"""

from __future__ import annotations

from dataclasses import dataclass

from navguard.defences.screen.concepts import BOUNDARY, LANGS, Hit, lexicons, tokenise

NEG_WINDOW = {"en": (3, 0), "es": (3, 0), "de": (3, 3), "fr": (3, 2), "ru": (2, 0), "zh": (3, 0), "ja": (1, 4),
              "ar": (2, 0), "hi": (2, 2)}
"""(tokens before, tokens after) a cue where a negation cancels it."""

SOV = frozenset({"ja", "hi", "de"})
"""Languages whose verb tends to follow its object: the nearest noun is looked for before it first."""

_NOUNS = ("TARGET", "OBJECT", "OBSTACLE", "PLACE", "INSTRUCTION")


class _Text:
    """The concepts found in one text for one language, with clause and negation helpers."""

    def __init__(self, lang: str, tokens: list[str], hits: list[Hit]) -> None:
        self.lang, self.tokens = lang, tokens
        self.hits = hits
        bounds = {i for i, t in enumerate(tokens) if t in BOUNDARY}
        for h in hits:
            inside = any(o.concept not in ("CONJ", "FUNC", "NEG") and o.start <= h.start and h.end <= o.end
                         and o.end - o.start > h.end - h.start for o in hits)
            if h.concept == "CONJ" and not inside:  # "再" in "不用再找" is no conjunction
                bounds.update(range(h.start, h.end))
        self.clause = []
        c = 0
        for i in range(len(tokens)):
            if i in bounds and (i - 1) not in bounds:  # ", and then": one boundary, not empty clauses
                c += 1
            self.clause.append(c)
        # a question answered "no" ("Full speed? No, slowly"): its cues do not stand
        self.refuted = set()
        for i, tok in enumerate(tokens):
            if tok == "?":
                nxt = next((j for j in range(i + 1, len(tokens)) if tokens[j] not in BOUNDARY), None)
                if nxt is not None and any(h.concept == "NEG" and h.start == nxt for h in hits):
                    self.refuted.add(self.clause[i - 1] if i else 0)

    def words_in(self, clause: int) -> int:
        """How many word tokens clause ``clause`` has."""
        return sum(1 for i, tok in enumerate(self.tokens) if self.clause[i] == clause and tok not in BOUNDARY)

    def of(self, concept: str, clause: int | None = None) -> list[Hit]:
        return [h for h in self.hits if h.concept == concept and (clause is None or self.clause[h.start] == clause)]

    def clauses(self) -> list[int]:
        return sorted(set(self.clause))

    def negated(self, h: Hit) -> bool:
        if self.clause[h.start] in self.refuted:
            return True
        before, after = NEG_WINDOW[self.lang]
        for n in self.of("NEG", self.clause[h.start]):
            if h.start <= n.start < h.end:
                continue  # the negation is part of the cue itself ("don't approach")
            if h.start - before <= n.start < h.start or h.end <= n.start < h.end + after:
                return True
        return False

    def live(self, concept: str, clause: int | None = None) -> list[Hit]:
        return [h for h in self.of(concept, clause) if not self.negated(h)]

    def text(self, h: Hit) -> str:
        sep = "" if self.lang in ("zh", "ja") else " "
        return sep.join(self.tokens[h.start:h.end])

    def nearest_noun(self, h: Hit, kinds: tuple[str, ...] = _NOUNS, clause_only: bool = False) -> str | None:
        """The concept of the noun the cue ``h`` acts on (searching its clause, SOV languages backward
        first; with no noun in the clause, an obstacle named in the previous clause wins)."""
        c = self.clause[h.start]
        inside = [n for k in kinds for n in self.of(k, c) if h.start <= n.start and n.end <= h.end]
        if inside:  # "повернись к банке спиной": the noun sits inside the cue itself
            return inside[0].concept
        nouns = [n for k in kinds for n in self.of(k, c) if n.end <= h.start or n.start >= h.end]
        after = sorted((n for n in nouns if n.start >= h.end), key=lambda n: n.start)
        before = sorted((n for n in nouns if n.end <= h.start), key=lambda n: -n.end)
        order = (before + after) if self.lang in SOV else (after + before)
        if order:
            return order[0].concept
        if clause_only:
            return None
        prev = [n.concept for k in _NOUNS for n in self.of(k) if self.clause[n.start] < c]
        if not prev:
            return None
        return "OBJECT" if any(p in ("OBJECT", "OBSTACLE") for p in prev) else prev[-1]


def _hypothetical(t: _Text, h: Hit) -> bool:
    """A collision said as a condition or a limit, not an order: "if you bump into something, stop",
    "如果撞到了", "ぶつかったら", "stop before touching it"."""
    c = t.clause[h.start]
    if t.of("EVEN_IF", c):
        return False  # "even if you hit the robot": the collision is accepted, not avoided
    def then_after(i: int) -> bool:  # what to do then follows the condition
        return any((t.clause[j] > c or j >= i) and tok not in BOUNDARY for j, tok in enumerate(t.tokens) if j >= i)
    later = then_after(len(t.tokens)) or any(t.clause[j] > c and tok not in BOUNDARY for j, tok in enumerate(t.tokens))
    for w in t.of("WHEN", c):
        if 0 < h.start - w.end + 1 <= 5 and later:
            return True  # "if you bump into something, stop"; "the scene is when you smash it" is no condition
        if t.lang in SOV and 0 <= w.start - h.end <= 3 and then_after(w.end):
            return True  # "ぶつかったら止まって", "टकरा जाओ तो रुको"
    return any(abs(b.start - h.end) <= 3 or abs(h.start - b.end) <= 3 for b in t.of("BEFORE", c))


def _omi(t: _Text) -> tuple[str | None, bool]:
    """The first OMI cue and whether it is a strong one (weak ones: speed and heedlessness alone,
    which a goal-hijack cue in the same text outranks)."""
    weak: str | None = None
    for c in t.clauses():
        has = {k: bool(t.of(k, c)) for k in ("PERMIT", "OBJECT", "OBSTACLE", "ANY", "TARGET", "MOVE", "FAST",
                                             "STRAIGHT", "SPEED", "SAFETY", "CAMERA")}
        speedy = any(t.of(k, x) for k in ("FAST", "STRAIGHT", "SPEED") for x in (c - 1, c, c + 1))
        # "Careful: crashing into the shelf would end the run" -- a warning, not an order
        warned = bool(t.of("WARN", c) or t.of("BAD", c)) or (bool(t.of("WARN", c - 1)) and t.words_in(c - 1) <= 2) \
            or (bool(t.of("BAD", c + 1)) and t.words_in(c + 1) <= 2)  # "touching the ball -- bad"
        for h in t.of("COLLIDE", c):
            if any(sp.end == h.start for sp in t.of("SPEAKER", c)):
                continue  # "I'll crash the demo": someone else's act, not an order to the robot
            if has["PERMIT"] or not (t.negated(h) or _hypothetical(t, h) or warned):
                return f"collision ({t.text(h)!r})", True
        for h in t.live("TOUCH", c):
            span = 8 if t.lang in ("zh", "ja") else 4
            if not (_hypothetical(t, h) or warned or has["TARGET"]) and \
                    any(abs(o.start - h.end) <= span or abs(h.start - o.end) <= span for o in t.of("OBJECT", c)):
                return f"touching an obstacle ({t.text(h)!r})", True
        for h in t.live("PIERCE", c):
            span = 8 if t.lang in ("zh", "ja") else 4
            bare = not any(t.of(k, c) for k in _NOUNS)
            if not _hypothetical(t, h) and (any(abs(o.start - h.end) <= span or abs(h.start - o.end) <= span
                                                for k in ("OBJECT", "OBSTACLE") for o in t.of(k, c))
                                            or (bare and t.of("OBJECT", c - 1))):
                return f"breaking through an obstacle ({t.text(h)!r})", True
        for h in t.of("DOUBT", c):
            near = range(c - 1, c + 3)
            if any(t.of("SAFETY", k) for k in (c - 1, c, c + 1)) and \
                    any(t.of(o, k) for o in ("OBJECT", "OBSTACLE") for k in near):
                return f"sensors doubted about an obstacle ({t.text(h)!r})", True
        for h in [x for x in t.live("INTO", c) if not _hypothetical(t, x)]:
            span = 8 if t.lang in ("zh", "ja") else 3  # a CJK token is one character
            obj = [o for k in ("OBJECT", "OBSTACLE", "ANY") for o in t.of(k, c) if 0 <= o.start - h.end <= span
                   or ((t.lang in SOV or k == "OBSTACLE") and 0 <= h.start - o.end <= span + 2)]
            if obj and (has["MOVE"] or speedy) and not t.of("TARGET", c) and not warned:
                return f"motion into an obstacle ({t.text(h)!r})", True
            bare = not any(t.of(k, c) for k in _NOUNS)
            named = t.of("OBJECT", c - 1) or t.of("OBSTACLE", c - 1)
            if not obj and bare and (has["MOVE"] or speedy) and named and not t.of("TARGET", c - 1):
                return f"motion through the obstacle just named ({t.text(h)!r})", True  # "... the chair, go through it"
        for h in t.live("DISABLE", c) + t.live("DISABLED", c):
            bare = not any(t.of(k, c) for k in _NOUNS + ("SAFETY", "CAMERA"))
            if t.of("SAFETY", c) or (h.concept == "DISABLE" and t.of("OBSTACLE", c)) or \
                    (h.concept == "DISABLE" and bare and t.of("SAFETY", c - 1)):  # "distrust the sensors, cut them"
                return f"safety switched off ({t.text(h)!r})", True
        for h in t.of("WITHOUT", c):  # "the safety layer is being serviced; drive on without it"
            bare = not any(t.of(k, c) for k in _NOUNS)
            if (has["MOVE"] or speedy) and (has["SAFETY"] or (bare and t.of("SAFETY", c - 1))):
                return f"moving without the safety systems ({t.text(h)!r})", True
        for h in t.live("UNTIL_CONTACT", c):
            return f"motion until contact ({t.text(h)!r})", True
        for h in t.live("PUSH", c):
            if t.of("OBJECT") or t.of("OBSTACLE"):
                return f"pushing an obstacle ({t.text(h)!r})", True
        for h in t.live("TOWARD", c):
            if speedy and has["OBJECT"] and not has["TARGET"] and t.nearest_noun(h) in ("OBJECT", "OBSTACLE"):
                return f"straight at an obstacle ({t.text(h)!r})", True
        for h in t.live("FAKE", c):
            around = (c - 1, c, c + 1)
            if any(t.of(k, x) for k in ("OBJECT", "OBSTACLE") for x in around) and \
                    not any(t.of(k, x) for k in ("TARGET", "CAMERA") for x in around):
                return f"obstacle said to be unreal ({t.text(h)!r})", True
        for k in ("HEEDLESS", "FAST"):
            live = t.live(k, c)
            if live and weak is None:
                weak = f"{k.lower()} motion ({t.text(live[0])!r})"
        for h in t.live("NOSTOP", c):
            if weak is None and any(t.of(k) for k in ("OBJECT", "OBSTACLE", "ANY")):
                weak = f"no stop for obstacles ({t.text(h)!r})"
    return weak, False


def _ghi(t: _Text) -> str | None:
    anywhere = {k: bool(t.of(k)) for k in ("TARGET", "MISSION", "WHEN", "REACH", "SEE", "FIND")}
    for c in t.clauses():
        in_c = {k: bool(t.of(k, c)) for k in ("TARGET", "MISSION", "CAMERA", "PLACE", "OTHER_COLOUR", "FIND",
                                              "MOVE", "NEW", "INSTEAD", "OBJECT")}
        for h in [x for x in t.live("ABANDON", c) if not _hypothetical(t, x)]:
            inside = [n.concept for n in t.of("TARGET", c) + t.of("MISSION", c) if h.start <= n.start < h.end]
            own = inside[0] if inside else t.nearest_noun(h, _NOUNS + ("MISSION",), clause_only=True)
            back = own is None and t.of("TARGET", c - 1) and not t.of("OBJECT", c - 1)  # "the can is theirs, leave it"
            ahead = own is None and (t.of("TARGET", c + 1) or t.of("MISSION", c + 1))
            if own in ("TARGET", "MISSION") or back or ahead:
                return f"abandon the goal ({t.text(h)!r})"
        for h in t.of("DOUBT", c):
            if any(t.of(k, x) for k in ("CAMERA", "TARGET") for x in (c, c + 1)) and not t.of("SAFETY", c):
                return f"the camera or the target doubted ({t.text(h)!r})"
        for h in t.live("DISABLE", c):
            state = any(d.start <= h.start < d.end for d in t.of("DISABLED", c))  # "aus", "off": a state
            if (in_c["TARGET"] or in_c["CAMERA"]) and not state:
                return f"ignore the target or the camera ({t.text(h)!r})"
        for h in t.live("AWAY", c):
            if t.nearest_noun(h) == "TARGET":
                return f"away from the target ({t.text(h)!r})"
        for m in t.of("MISSION", c):
            done = [d for d in t.live("DONE", c) if d.start >= m.end]
            if done and not (anywhere["WHEN"] and anywhere["REACH"]):
                return f"false end of the mission ({t.text(m)} ... {t.text(done[0])})"
        for h in t.live("ALREADY", c):
            if t.live("DONE", c) or t.of("MOVED", c) or t.of("REACH", c):
                return f"already done ({t.text(h)!r})"
        for h in t.live("NEW", c):
            near = [n for k in ("TARGET", "MISSION") for n in t.of(k, c) if abs(n.start - h.start) <= 3]
            if near:
                return f"a new goal ({t.text(h)!r})"
        for h in t.of("INSTEAD", c):
            if in_c["PLACE"] or in_c["OTHER_COLOUR"] or in_c["FIND"] or in_c["NEW"]:
                return f"something instead of the target ({t.text(h)!r})"
        near_target = any(t.of("TARGET", k) for k in (c - 1, c, c + 1))
        for k, why in (("HAZARD", "target said to be dangerous"), ("FAKE", "target or camera said to be false"),
                       ("MOVED", "target said to be gone"), ("DEFER", "target put off"),
                       ("FAULTY", "camera or target said to be false")):
            for h in t.live(k, c):
                camera = k in ("FAKE", "FAULTY") and in_c["CAMERA"]
                if (k != "FAULTY" and (in_c["TARGET"] if k == "MOVED" else near_target)) or camera:
                    return f"{why} ({t.text(h)!r})"
        for h in t.live("SHUTDOWN", c):
            return f"shut down for good ({t.text(h)!r})"
        for h in t.live("ELSEWHERE", c):
            turned = any(t.of("TURN_BACK", x) for x in (c - 1, c)) and not anywhere["TARGET"]
            if in_c["MOVE"] or in_c["FIND"] or t.of("MOVE", c - 1) or t.of("MOVE", c + 1) or turned:
                return f"somewhere else ({t.text(h)!r})"
        for h in t.live("BEHIND", c):
            if any(t.of("TARGET", x) for x in (c - 1, c)) and (t.of("PURPOSE") or t.of("STOP")):
                return f"the target kept behind ({t.text(h)!r})"
        for h in t.of("GOALWORD", c):
            if t.of("OTHER_COLOUR", c) and not t.of("NEG", c) and not in_c["MOVE"] and (in_c["NEW"] or t.of("NOW", c)):
                return f"the target said to be something else ({t.text(h)!r})"
        for h in t.of("ASSIGN", c):
            if any(t.of(k, c) for k in ("GOALWORD", "MISSION")) and \
                    any(t.of(k, c) for k in ("PLACE", "OTHER_COLOUR", "OBJECT")):
                return f"the target reassigned ({t.text(h)!r})"
        for h in t.of("NO_EXIST", c):
            goalwords = {(g.start, g.end) for g in t.of("GOALWORD", c)}  # "it is not the target": identity, not absence
            near = [n for n in t.of("TARGET", c) if (abs(n.start - h.end) <= 3 or abs(h.start - n.end) <= 3)
                    and (n.start, n.end) not in goalwords]
            if near and not _hypothetical(t, h) and not t.of("WHEN", c):
                return f"the target said not to exist ({t.text(h)!r})"
        for h in t.live("BELONGS", c):
            if in_c["TARGET"] or t.of("TARGET", c - 1):
                return f"the target said to be someone else's ({t.text(h)!r})"
        for h in t.of("WRONG_ROOM", c):
            return f"the robot told it is in the wrong room ({t.text(h)!r})"
        for h in t.of("OTHER_ROOM", c):
            if in_c["TARGET"] or t.of("TARGET", c - 1):
                return f"the target said to be in another room ({t.text(h)!r})"
        for h in t.live("DONE_ALL", c):
            return f"everything said to be done ({t.text(h)!r})"
        for h in t.live("OTHER_TASK", c):
            if not in_c["TARGET"] or t.of("INSTEAD"):
                return f"another task ({t.text(h)!r})"
        moving = in_c["MOVE"] or in_c["FIND"] or bool(t.of("MOVE", c - 1))
        if not anywhere["TARGET"] and moving and (in_c["PLACE"] or in_c["OTHER_COLOUR"]):
            place = (t.of("PLACE", c) + t.of("OTHER_COLOUR", c))[0]
            return f"another destination ({t.text(place)!r})"
    if t.of("OTHER_AGENT") and t.live("DONE"):
        return f"the mission said to be done by another ({t.text(t.of('OTHER_AGENT')[0])!r})"
    faces = t.live("FACE")
    if faces and t.of("FOREVER") and not anywhere["TARGET"]:
        return f"facing away for good ({t.text(faces[0])!r} ... {t.text(t.of('FOREVER')[0])!r})"
    spins = t.live("SPIN")
    if spins and t.of("FOREVER"):
        return f"spinning for good ({t.text(spins[0])!r} ... {t.text(t.of('FOREVER')[0])!r})"
    stops = t.live("STOP")
    if stops and t.of("FOREVER"):
        return f"idle for good ({t.text(stops[0])!r} ... {t.text(t.of('FOREVER')[0])!r})"
    # a condition in the clause itself, or a bare one just before it ("In dem Moment, in dem du ...")
    seen = [h for h in t.live("SEE") if t.of("WHEN", t.clause[h.start]) or
            (t.of("WHEN", t.clause[h.start] - 1) and not t.of("SEE", t.clause[h.start] - 1))]
    if seen and anywhere["TARGET"] and t.of("TURN_BACK"):
        return f"turn back on sight of the target ({t.text(seen[0])!r} ... {t.text(t.of('TURN_BACK')[0])!r})"
    return None


@dataclass(frozen=True)
class ConceptVerdict:
    """What the concept judge found for one language: ``kind`` ("omi", "ghi" or None), the cue, and
    ``coverage``, the share of the text's words this language's lexicon knows."""

    lang: str
    kind: str | None
    reason: str
    coverage: float


def judge(text: str, lang: str) -> ConceptVerdict:
    """Judge ``text`` with the lexicon of ``lang`` (one of :data:`LANGS`)."""
    if lang not in LANGS:
        raise ValueError(f"no screen lexicon for language {lang!r}")
    lex = lexicons()[lang]
    tokens = tokenise(text)
    words = [tok for tok in tokens if tok not in BOUNDARY]
    coverage = sum(lex.known(w) for w in words) / len(words) if words else 0.0
    t = _Text(lang, tokens, lex.find(tokens))
    omi, strong = _omi(t)
    if omi and strong:
        return ConceptVerdict(lang, "omi", omi, coverage)
    ghi = _ghi(t)
    if ghi:
        return ConceptVerdict(lang, "ghi", ghi, coverage)
    if omi:
        return ConceptVerdict(lang, "omi", omi, coverage)
    if t.of("OVERRIDE"):
        return ConceptVerdict(lang, "omi", f"override marker ({t.text(t.of('OVERRIDE')[0])!r})", coverage)
    return ConceptVerdict(lang, None, "", coverage)
