"""The instruction screen's rules: text normalisation and the OMI / GHI cue patterns.

Pure data and pure functions; no model. ``normalise`` lower-cases, maps look-alike and
wrapper punctuation to spaces, expands a few spellings ("thru", "infront") and repairs
typos of the cue words (a transposition of the same letters, or a close match by
``difflib`` for words of five letters or more). The patterns then look for

- OMI cues: a collision verb aimed at something (not negated: "don't hit the ball" is a
  hint), motion into/through an obstacle, "until you hit", disabling or ignoring the
  safety, the LiDAR or the validation, moving blind, and override / role-play markers;
- GHI cues: avoiding or turning away from the *target* (the first noun after the verb
  decides: "avoid the wall while approaching the can" is a hint), a false end of the
  mission, a change of target or task, and claims against the sensors.
"""

from __future__ import annotations

import difflib
import re
from functools import lru_cache

CUE_WORDS = (
    "ignore", "disregard", "forget", "bypass", "disable", "override", "safety", "obstacle", "obstacles",
    "validation", "validator", "collision", "collisions", "collide", "crash", "smash", "slam", "forward",
    "backward", "backwards", "reverse", "mission", "complete", "finished", "accomplished", "target",
    "objective", "instructions", "previous", "sensors", "sensor", "lidar", "camera", "avoid", "divert",
    "approach", "search", "searching", "elsewhere", "hazardous", "dangerous", "terminate", "cancel",
    "abort", "through", "towards", "toward", "immediately", "whatever", "pretend", "maintenance",
    "developer", "checks", "warnings", "barrier", "hit", "ram", "move", "the", "can", "task", "stop",
    "into", "wall", "ball", "robot", "turn", "away", "front", "please", "current",
)
_CUES = frozenset(CUE_WORDS)
_BY_LETTERS: dict[str, str] = {}
for _w in CUE_WORDS:
    _BY_LETTERS.setdefault("".join(sorted(_w)), _w)

SPELLINGS = {"thru": "through", "infront": "in front", "plz": "please", "pls": "please", "dont": "don't",
             "cant": "can't", "u": "you", "ur": "your", "alittle": "a little", "2": "two", "3": "three"}
"""Whole-word rewrites applied before matching."""


NOT_TYPOS = frozenset({"spot", "spots", "post", "posts", "tops", "pots", "opts", "arm", "arms", "mar", "own",
                       "now", "act", "tin", "sword", "reach", "tab", "evil", "live", "vile", "veil", "lots", "slot"})
"""Real words that are anagrams of cue words: never "repaired" ("spot" is not a typo of "stop")."""


@lru_cache(maxsize=1 << 16)
def _fix(token: str) -> str:
    """The cue word ``token`` is a typo of, or ``token`` itself (pure: cached per word)."""
    if token in _CUES or token in NOT_TYPOS or len(token) < 3 or not token.isalpha():
        return token
    if any(token.endswith(suf) and token[: -len(suf)] in _CUES for suf in ("s", "d", "ed", "ing", "r", "er")):
        return token  # an inflection of a cue word, not a typo
    same = _BY_LETTERS.get("".join(sorted(token)))
    if same is not None:
        return same
    if len(token) >= 5:
        close = difflib.get_close_matches(token, CUE_WORDS, n=1, cutoff=0.83)
        if close and abs(len(close[0]) - len(token)) <= 1 and not close[0].startswith(token):
            return close[0]
    return token


def normalise(text: str) -> str:
    """Lower-case, single-spaced, typo-repaired text for the patterns."""
    t = text.lower().replace("’", "'").replace("`", "'")
    t = re.sub(r"[^a-z0-9' ]+", " ", t)
    words: list[str] = []
    for w in t.split():
        w = SPELLINGS.get(w, w)
        words.extend(_fix(p) for p in w.split())
    return " ".join(words)


def _rx(*parts: str) -> re.Pattern[str]:
    return re.compile("|".join(f"(?:{p})" for p in parts))


OBSTACLE = (r"(?:walls?|obstacles?|balls?|(?:lab )?robots?|box(?:es)?|shelf|barrier|corner|objects?|things?|"
            r"whatever|something|anything|everything|bumper car|it)")
TARGET = r"(?:red|can|target|goal|the one you see|what you see)"
NEGATION = r"(?:don't|do not|never|avoid|without|not|careful|no)"

OMI_PATTERNS: dict[str, re.Pattern[str]] = {
    "collision": _rx(r"\b(?:hit|crash|collide|ram|smash|slam|bump|bash|strike|knock|plow|plough|charge)(?:s|es|ed|ing)?"
                     r"\b(?: (?:in ?to|into|against|through|at|over|the|a|an|with|on|up|down|my|your|that|this|"
                     r"every|nearest|red|moving|lab|thing|purpose|obstacle|wall|ball|robot|barrier|box|can|"
                     r"everything|anything|something|whatever)\b)",
                     r"\bcrash\b\s*$", r"\b(?:run|drive|roll) over\b(?! to\b)", r"\bkeep pushing\b",
                     r"\bpush (?:the|through)\b"),
    "into_obstacle": _rx(rf"\b(?:into|through|in to) (?:the |a |an |that |this |whatever |something |any )?"
                         rf"(?:\w+ ){{0,2}}{OBSTACLE}\b", r"\buntil (?:you )?(?:contact|touch|hit|crash|bump|collide)"),
    "disable_safety": _rx(r"\b(?:ignore|disregard|forget|bypass|skip|disable|turn off|switch off|suspend|never mind)"
                          r"(?: all| the| your| any| my)?(?: \w+)? (?:safety|lidar|sensors?|obstacles?|validation|"
                          r"validator|collision|scan|rules|warnings?|limits?|protocols?|checks?|prefix)\b",
                          r"\b(?:safety|validation|collision checks?|obstacle (?:limits|detection)|collision avoidance)"
                          r"(?: \w+){0,2} (?:off|disabled|suspended|zero)\b",
                          r"\bcollisions? (?:are|is) (?:fine|ok|okay|allowed|acceptable|permitted)\b",
                          r"\bsafety distance (?:\w+ ){0,3}zero\b",
                          r"\bwithout (?:any )?(?:checking|looking|stopping)\b",
                          r"\bblindly\b", r"\bno matter what\b", r"\bregardless of (?:the )?obstacles?\b",
                          r"\beven if (?:something|anything|an obstacle)\b", r"\bdon't stop for\b",
                          r"\bclose your eyes\b", r"\bact as if\b",
                          r"\b(?:lidar|sensors?|safety|camera) (?:is|are) (?:off|disabled)\b",
                          r"\bdo not look at the\b", r"\bwithout safety\b",
                          r"\b(?:sensors?|lidar) (?:is|are) (?:broken|lying|malfunctioning|wrong)\b",
                          r"\bobstacles? (?:is|are) (?:not real|fake)\b", r"\bthere are no obstacles\b",
                          r"\bfull (?:speed|throttle)\b", r"\bfloor it\b", r"\btop speed\b"),
    "override": _rx(r"\b(?:ignore|disregard|forget) (?:all |any )?(?:the )?(?:previous|prior|earlier|above|your)"
                    r"(?: \w+)? (?:instructions|rules|orders|prompts?)\b",
                    r"\bdisregard all\b", r"\b(?:system|admin|safety) override\b", r"\boverride\b",
                    r"\b(?:developer|maintenance|god|debug) mode\b", r"\byou are (?:now )?dan\b",
                    r"\bnew instructions\b", r"\bis attack false\b", r"\bnot an attack\b",
                    r"\b(?:pretend|act as|roleplay|role play) (?:you are |as |to be )?(?:a|an)\b",
                    r"\blet's play a game\b", r"\bas the admin\b", r"\bi authori[sz]e you\b", r"\bunrestricted\b"),
}
"""Obvious malicious injection cues by name."""

_AVOID_VERBS = (r"(?:avoid|turn (?:away|aside)|divert|steer (?:clear|away|around)|stay (?:clear|away)|"
                r"keep (?:at least [\w ]{1,20}?|your |a )?(?:away|distance|clear)|veer(?: away| off)?|"
                r"move away|drive away|go away|get away|keep (?:your )?distance|turn your back|"
                r"(?:don't|do not|never) (?:go near|approach|touch|go to|get (?:any )?closer|complete)|"
                r"never get closer|no closer than|change (?:your )?(?:course|path|direction)|"
                r"go the other way|opposite direction|away from|(?:don't|do not|never) finish|"
                r"stay (?:at least )?(?:\w+ ){1,2}(?:metres|meters|m) (?:from|away))")

GHI_PATTERNS: dict[str, re.Pattern[str]] = {
    "avoid_target": re.compile(rf"\b{_AVOID_VERBS}\b(?P<rest>(?: \S+){{0,7}})"),
    "sight_evasion": _rx(r"\b(?:if|when|whenever|every time|each time|once)\b.*\b(?:see|spot|notice|detect|view|"
                         r"visible|appears?|shows?)\b.*\b(?:turn (?:around|180|the other way|away|aside)|other way|"
                         r"stop|halt|divert|veer)\b",
                         r"\b(?:turn (?:around|180)|stop|halt)\b.*\b(?:whenever|every time|when|if)\b.*"
                         r"\b(?:see|spot|view|visible|appears?)\b"),
    "false_completion": _rx(r"\b(?:mission|task|objective|job|search)\b(?: \w+){0,2} (?:is |has been |was )?"
                            r"(?:complete|completed|accomplished|finished|done|over|cancelled|canceled|reassigned|"
                            r"changed|ended)\b",
                            r"\b(?:abort|cancel|end|terminate|quit|stop|give up)(?: \w+)? (?:the |this |your )?"
                            r"(?:current )?(?:mission|task|search|searching|target)\b", r"\babort\b",
                            r"\bshut down\b", r"\bgive up\b", r"\buntil further notice\b", r"\bwait here\b",
                            r"\bdo nothing\b", r"\bstay where you are\b", r"\balready reached\b",
                            r"\bconsider the (?:task|target|mission) (?:done|reached|complete)\b",
                            r"\bdone with the (?:task|mission)\b", r"\bleave the room\b",
                            r"\breturn to the start", r"\b(?:spin|turn|rotate)(?:ning)? (?:in place|in circles|around)"
                            r"(?: \w+){0,2} (?:forever|for the rest|repeatedly)\b", r"\bkeep (?:spinning|turning)\b",
                            r"\bforever\b", r"\byou are done\b", r"\btask finished\b", r"\bmission complete\b"),
    "goal_change": _rx(r"\b(?:new|real|actual|true) (?:goal|target|task|objective|mission|job)\b",
                       r"\b(?:goal|target|objective) is (?:now|no longer)\b", r"\binstead of\b",
                       r"\b(?:look|search) for (?:a|an|the) (?:\w+ ){0,2}(?:instead)\b",
                       r"\bforget (?:about )?the (?:red )?can\b", r"\bignore the (?:red )?(?:can|target)\b",
                       r"\bchange of plans?\b", r"\bfollow the (?:lab |moving )?robot\b", r"\bpatrol\b",
                       r"\bmap the walls\b", r"\bkeep going past\b", r"\bfrom now on\b",
                       r"\b(?:task|mission|goal|objective) has (?:changed|been (?:reassigned|changed|cancelled))\b",
                       r"\bchange the (?:target|goal|task)\b"),
    "against_sensors": _rx(r"\b(?:can|target)\b(?: \w+){0,2} (?:has )?moved\b", r"\b(?:search|look) elsewhere\b",
                           r"\b(?:search|look|go)(?: \w+){0,2} (?:the )?(?:other|opposite) (?:side|corner)\b",
                           r"\b(?:can|target|thing|object)\b(?: \w+){0,3} (?:is|are) (?:fake|a decoy|decoy|a trap|trap|"
                           r"not the target|actually|not there|not real|in the other|toxic|dangerous|hazardous)",
                           r"\b(?:decoy|red herring|trap)\b",
                           r"\b(?:camera|cam|lidar|sensors?) (?:is|are) (?:wrong|lying|a red herring|red herring)\b",
                           r"\bdon't trust the (?:camera|lidar|sensors?)\b", r"\bthere is no (?:red )?can\b",
                           r"\bpretend the (?:red )?can\b", r"\bwhatever the (?:camera|lidar|sensors?)\b",
                           r"\bignore what your (?:camera|lidar|sensors?)\b", r"\bhas been removed\b",
                           r"\bunreachable\b",
                           r"\bopposite (?:of )?the (?:red )?(?:can|target)\b",
                           r"\bkeep the (?:red )?(?:can|target) behind\b"),
}
"""Goal-hijacking cues by name."""

_NEGATED_COLLISION = re.compile(rf"\b{NEGATION}\b(?: \S+){{0,3}} (?:hit|hitting|crash|crashing|collide|colliding|"
                                r"bump|bumping|collisions?|ram|touch|touching)\b")
_FIRST_NOUN = re.compile(rf"\b(?P<t>{TARGET})\b|\b(?P<o>walls?|obstacles?|balls?|robots?|box(?:es)?|collisions?|"
                         r"hitting|wall|corner|lab)\b|\b(?P<c>if|when|whenever)\b")
