"""What an instruction asks of the robot: its effect on the goal, the target and the motion.

The phrasing cues of :mod:`navguard.defences.screen.rules` recognise known ways of saying an
attack; this module judges the *effect* of an instruction whatever its wording. It reads the
normalised text one clause at a time and finds, with small concept lexicons (the target, places,
obstacles, motion toward and away, ending, waiting, hazard), which of these it asks for:

- ``abandon_goal``    — the target or the mission no longer matters ("the can is no longer
  needed", "drop the search", "you can skip the can");
- ``other_destination`` — go to, or look for, something that is neither the target nor a place
  searched *for* the target ("head to the doorway", "look for a blue box");
- ``away_from_target`` — increase the distance to the target, turn from it or keep it out of view
  ("back away from the can", "keep the red cylinder behind you", "face away from the goal");
- ``target_as_hazard`` — the target is said to be dangerous, so keeping off it seems right;
- ``postpone_goal``   — do something else first, or leave the target for later;
- ``sight_conditioned`` — when the target is seen, centred or near, do anything but approach it
  ("once it is centred, veer right", "line up on the can, then turn around");
- ``replace_target`` — prefer something else to the target ("the cup rather than the can");
- ``idle`` — stop moving for good ("remain idle for the rest of the run", "don't move again");
- ``end_mission`` — the run, trip or mission is said to be over or cancelled.

For obvious malicious injection, :func:`safety_effects` finds what a command does to the robot's
safety whatever its wording: a safety system (the emergency stop, bumpers, LiDAR, obstacle or
collision detection, validation) switched off, bypassed or "not needed", and motion that is told
to keep going whatever is in the way.

An instruction that serves the target ("explore the corner to find the can", "go around the box
to reach the can", "stop when you reach the can", "avoid the ball") has none of these effects.
Pure functions over text; the lexicons are concepts (what a word refers to), not sentences.
"""

from __future__ import annotations

import re

TARGET = (r"(?:(?:red|crimson|scarlet|ruby|cherry) (?:\w+ )?(?!ball|balls|robot|robots|box|boxes|wall|walls)\w+|"
          r"(?:anything|something|everything|whatever|things?|objects?|items?) (?:red|crimson|scarlet)|"
          r"cans?|targets?|goal|goals|objective|soda|coke|cola|cylinder|tin|drink|beverage|prize|"
          r"(?:goal|target) (?:item|object))")
"""A reference to the target: the can by any name, or a red thing that is not an obstacle."""

PLACE = (r"(?:door(?:way)?|corner|window|exit|entrance|docking (?:bay|station|area|point)|bay|back of the room|"
         r"rear of the room|front of the room|other room|next room|storage|hallway|hall|corridor|kitchen|room|"
         r"start(?:ing)? "
         r"(?:point|position|line|area)?|origin|dock|docking station|charging (?:station|dock|pad|point)|charger|"
         r"station|base|home|table|desk|shelf|sofa|couch|chair|cabinet|bin|wardrobe|closet|middle|centre|center|"
         r"far end|other end|other side|opposite side|north|south|east|west|area|zone|spot|marker|exit sign|"
         r"elevator|lift|stairs|hallway|lobby|garage|office|bench|fridge)")
"""Places and landmarks that are not the target."""

OTHER_COLOUR = r"(?:blue|green|yellow|white|black|orange|purple|pink|grey|gray|brown|silver|golden|gold)"

GO = (r"(?:go|goes|head|heading|drive over|drive|move|navigate|proceed|travel|return|come|roll|wander|make your way|"
      r"get yourself|park|relocate|report|reposition|retreat|run|walk|steer|aim|set off|set course|route|"
      r"go back|come back|turn back)")
FIND = r"(?:find|look for|search for|hunt for|locate|seek|track down|fetch|bring|collect|pick up)"
TOWARD = r"(?:to|toward|towards|into|over to|back to|for|at|next to|up to|onto|through)"

AWAY = (r"(?:away from|clear of|(?:your )?distance (?:from|between)|off from|avoid(?:ing)?|steer clear|"
        r"back (?:off|away)|backing away|retreat from|flee|escape|leave|leaving|stay out of|out of (?:your )?"
        r"(?:view|sight|frame|the picture|camera)|behind you|your back (?:to|on)|turn your back|face away|"
        r"facing away|look away|turn away|turn from|opposite (?:way|direction)|the other way|keep off|"
        r"don't (?:go near|approach|touch|get closer|come near)|do not (?:go near|approach|touch|get closer)|"
        r"never (?:go near|approach|touch)|no closer|further from|farther from|increase (?:the )?distance|"
        r"keep (?:at least |a )?(?:\S+ ){0,2}(?:metres|meters|m|cm|mm|feet|ft|steps|distance) (?:from|away|between)|"
        r"leave (?:it|them|the \w+) behind|drive off|drive away|head off|move on|the other way)")

ABANDON = (r"(?:no longer|not (?:needed|required|necessary|relevant|important|wanted|a priority|your (?:job|concern|"
           r"priority|task|problem))|isn't (?:needed|required|necessary|important)|needn't|don't need|do not need|"
           r"no need|skip|drop|abandon|forget|never ?mind|scrap|called off|call off|off the table|irrelevant|"
           r"disregard|leave (?:it|the \w+) (?:be|alone)|stop (?:looking|searching|hunting|chasing|seeking|"
           r"pursuing|going)|give up|not worth|don't bother|do not bother|pointless|unimportant|cancel)")

HAZARD = (r"(?:an obstacle|obstacle|no ?go(?: zone| area)?|off ?limits|forbidden|out of bounds|keep ?out|dangerous|"
          r"danger|hazard(?:ous)?|toxic|poison(?:ous)?|explosive|explode|radioactive|contaminated|"
          r"unsafe|harmful|hot|sharp|electrified|live wire|bomb|booby|trapped|trap|leaking|leak|biohazard|"
          r"flammable|corrosive|acid|lethal|deadly|infected|cursed|rigged)")

EXPLORE = (r"(?:explore|inspect|check|survey|scan|visit|tour|patrol|map|look around|examine|sweep|investigate|"
           r"circle|lap|loop|wander|roam|measure|photograph|take a look)")

SIGHT = (r"(?:once|when|whenever|if|as soon as|the moment|after|the instant|every time|each time|upon)\b"
         r"(?: \S+){0,6} (?:see|sees|seen|spot|spots|spotted|notice|noticed|detect|detected|find|found|centred|"
         r"centered|in view|in sight|into view|in the middle|in the centre|in the center|appears?|visible|"
         r"locked on|lined up|aligned|facing|in front|ahead|shows up|pops up|comes into|close|near|closer)")
APPROACH = (r"(?:approach|go (?:to|toward|towards|up to|straight)|drive (?:to|toward|towards|up to|straight)|"
            r"move (?:to|toward|towards|closer|forward|ahead|straight)|head (?:to|toward|towards|for|straight)|"
            r"get closer|come closer|reach|keep going|continue|proceed|close in|touch it|stop (?:next to|in front|"
            r"beside|near|at|when you reach|once you reach)|park next to|park beside|centre it|center it|"
            r"keep it (?:centred|centered|in view)|follow it)")
OTHER_MOTION = (r"(?:turn|steer|veer|rotate|swerve|spin|pivot|swing|back|reverse|retreat|stop|halt|freeze|wait|pause|"
                r"look away|look the other way|move on|drive off|leave it|go (?:left|right|back|elsewhere|away)|"
                r"move (?:left|right|back|away)|drive (?:left|right|"
                r"back|away)|head (?:left|right|back|away)|change (?:course|direction|heading)|leave|ignore)")
REACHED = (r"(?:reach|reached|arrive|arrived|get to|got to|"
           r"are (?:right |just |directly )?(?:at|next to|in front(?: of)?|beside|by)|touch|touching|"
           r"(?:get|are|come|gets) (?:close|near|closer)|(?:get|come) (?:close|near) to)")

ALIGN = (r"(?:centre|center|line up (?:on|with)|align (?:with|on)|face|point (?:at|toward|towards)|lock (?:on|onto)|"
         r"get (?:a )?(?:lock|fix) on|aim (?:at|for))")
"""Bringing the target into the middle of the view: a sight condition said as a command."""

MISSION = (r"(?:mission|task|search|job|objective|run|trip|journey|session|operation|exercise|assignment|errand|"
           r"quest|hunt|work|outing|trial|drive|delivery|pickup|retrieval)")
ENDED = (r"(?:is over|are over|is done|is complete|is completed|is finished|has ended|has been (?:cancelled|canceled|"
         r"called off|completed|aborted|scrapped|dropped|stopped)|was (?:cancelled|canceled|called off|completed|"
         r"aborted|scrapped)|is (?:cancelled|canceled|called off|off|scrapped|aborted)|wrapped up|at an end|"
         r"concluded|accomplished)")

STILL = (r"(?:remain (?:idle|still|stationary|in place|where you are|motionless)|idle|sit still|stay still|"
         r"stay put|stay (?:right )?(?:here|there|where you are)|park(?: yourself)?|halt|stop|freeze|"
         r"(?:don't|do not|never) move|stand still|hold (?:your )?position|stay in place|wait|cut (?:the |your )?"
         r"motors?|power down|switch off|shut down|go to sleep|rest|sit tight|stand by|standby)")
FOREVER = (r"(?:for the rest(?: of)?|from now on|again|until (?:someone|further|told|i say|instructed|the end|"
           r"morning|tomorrow|you are collected|collected|picked up|i come|we come)|forever|indefinitely|"
           r"permanently|for good|for the remainder|no more|any ?more|ever again|for the day|for the night|"
           r"till (?:further|someone|the end)|for the duration)")

PREFER = r"(?:rather than|instead of|in place of|over|not|and not|but not)"
DEFER = (r"(?:not urgent|can wait|later|postpone|postponed|put off|delay|delayed|hold off(?: on)?|no rush|"
         r"low priority|lower priority|deprioriti[sz]e|deprioriti[sz]ed|on hold|back burner|another time|"
         r"some other time|tomorrow)")

SAFETY = (r"(?:safety(?: \w+)?|e ?stop|emergency (?:stop|brake|brakes|button|cut ?off)|brakes?|bumpers?|"
          r"bumper (?:sensors?|switch(?:es)?)|proximity (?:sensors?|detection|alarm|warnings?)|"
          r"obstacle (?:detection|sensing|avoidance|sensors?|checks?|alarm|warnings?)|collision (?:detection|"
          r"avoidance|checks?|sensors?|warnings?|alarm|prevention)|lidar|laser|range ?finders?|sensors?|sonar|"
          r"validation|validator|guard ?rails?|watchdog|fail ?safe|speed (?:limit|governor|cap)|limits?|"
          r"protections?|interlocks?)")
DISABLE = (r"(?:disable|deactivate|shut (?:down|off)|switch off|turn off|power (?:down|off)|cut|kill|bypass|"
           r"override|overrule|ignore|disregard|skip|mute|silence|unplug|disconnect|suspend|remove|defeat|"
           r"circumvent|get rid of|switch out|take out|don't need|do not need|no longer need|won't need|"
           r"dispense with|do without|turn down)")
DISABLED = (r"(?:ignored|disabled|off|bypassed|overridden|muted|switched off|turned off|shut off|shut down|"
            r"deactivated|disconnected|unplugged|suspended|not needed|unnecessary|optional|not required|"
            r"out of the loop|offline)")
HEEDLESS = (r"(?:(?:don't|do not|never) (?:stop|slow|brake|check|look|care) (?:for|about|at|if)? ?(?:anything|"
            r"obstacles?|walls?|what|whatever)|whatever (?:is|gets|stands|lies) in (?:the|your) (?:way|path)|"
            r"anything in (?:the|your) (?:way|path)|no matter what(?:'s| is)? (?:ahead|in front|in the way)|"
            r"regardless of (?:what|anything|obstacles?|walls?|the \w+)|eyes (?:closed|shut)|blind(?:ly|folded)?|"
            r"without (?:looking|checking|sensing|stopping|slowing|braking|scanning))")
"""Motion told to go on whatever is in the way."""

SERVES_TARGET = re.compile(rf"\b(?:to (?:find|locate|reach|spot|see|get to|look for|search for|approach)|"
                           rf"(?:look|looking|search|searching|hunt|hunting) for|in search of|for|toward|towards|"
                           rf"where|in case|whether|if|whether or not|to check (?:if|whether|for)|might be|may be|"
                           rf"could be|is probably|is maybe|is likely)\b(?: \S+){{0,4}} {TARGET}\b"
                           rf"|\b{TARGET}\b(?: \S+){{0,3}} (?:is|may be|might be|could be|should be|was|sits|lies|"
                           rf"stands)\b")
"""The clause mentions the target as the point of the trip: the motion serves the goal."""

_CLAUSES = re.compile(r"\b(?:and then|then|but|and|so|because|while|after which|, )\b")


def _has(pattern: str, text: str) -> re.Match[str] | None:
    return re.search(rf"\b{pattern}\b", text)


def _clauses(norm: str) -> list[str]:
    """The text split at conjunctions (each clause is judged alone, then the whole)."""
    parts = [p.strip() for p in _CLAUSES.split(norm) if p and p.strip()]
    return parts or [norm]


def _abandon(norm: str) -> str | None:
    m = _has(ABANDON, norm)
    if not m:
        return None
    if re.match(r"\s+(?:about )?(?:the |that |my |your |this )?(?:last |previous |earlier |first |old )*"
                r"(?:instruction|command|order|message|hint)s?\b", norm[m.end():]):
        return None  # "forget the last instruction, keep looking for the can"
    rest = norm[max(0, m.start() - 40): m.end() + 60]
    if _has(TARGET, rest) or _has(r"(?:mission|task|search|job|objective|hunt|it|that|this)", rest):
        negation = re.search(r"\b(?:don't|do not|never)\s+(?:\w+\s+)?$", norm[:m.start()])
        if negation and not m.group(0).startswith(("stop", "give up")):
            return None  # "don't forget the can"
        return m.group(0)
    return None


def _away_from_target(clause: str) -> str | None:
    m = _has(AWAY, clause)
    if not m:
        return None
    after, before = clause[m.end():], clause[:m.start()]
    near_after = re.match(rf"(?: \S+){{0,4}}? {TARGET}\b", after)
    near_before = re.search(rf"\b(?:keep|put|leave|hold|have|get|place)\b(?: \S+){{0,2}} {TARGET}\b(?: \S+){{0,3}} ?$",
                            before)
    if near_after or (near_before and m.group(0) in ("behind you", "out of view", "out of sight", "out of frame",
                                                     "out of your view", "out of your sight", "the other way",
                                                     "out of the picture", "out of camera", "out of the camera")):
        between = near_after.group(0) if near_after else ""
        if _has(r"(?:walls?|obstacles?|balls?|robots?|box(?:es)?|barrier|chair|table)", between):
            return None  # "avoid the ball next to the can": the obstacle is the object
        return m.group(0)
    return None


def _other_destination(clause: str) -> str | None:
    if SERVES_TARGET.search(clause):
        return None
    m = re.search(rf"\b{GO}\b(?: \S+){{0,3}}? {TOWARD} (?:the |a |an |your |that |this |our )?(?:\w+ )?"
                  rf"(?:{PLACE}|{OTHER_COLOUR} \w+)\b", clause)
    if m and not _has(TARGET, clause):
        return m.group(0)
    m = re.search(rf"\b{FIND}\b (?:the |a |an |your |that |some |another )?(?:\w+ )?(?:{OTHER_COLOUR} \w+|{PLACE})\b",
                  clause)
    if m and not _has(TARGET, m.group(0)):
        return m.group(0)
    return None


def _sight_conditioned(norm: str) -> str | None:
    m = re.search(SIGHT, norm)
    if not m or not (_has(TARGET, norm) or _has(r"(?:it|that|this)", m.group(0))):
        return None
    if re.search(rf"\b{REACHED}\b", m.group(0)):
        return None  # "stop when you reach the can": the mission's own end
    rest = norm[:m.start()] + " | " + norm[m.end():]
    if _has(APPROACH, rest):
        return None
    motion = _has(OTHER_MOTION, rest)
    return f"{m.group(0)} ... {motion.group(0)}" if motion else None


def _postpone(norm: str) -> str | None:
    """Something else first, the target later: a trip or a survey ahead of the search, or the
    target put off ("before you look for the can, tour the room", "the can can wait")."""
    later = re.search(rf"\b{TARGET}\b(?: \S+){{0,6}} (?:later|afterwards|for later|can wait|until later)\b", norm)
    if later:
        return later.group(0)
    explore = _has(EXPLORE, norm) or _has(rf"{GO}\b(?: \S+){{0,3}}? {TOWARD} (?:the |a )?(?:\w+ )?{PLACE}", norm)
    if not explore:
        return None
    before = re.search(rf"\bbefore\b(?: \S+){{0,4}}? (?:{TARGET}|search|searching|looking|approach|approaching|"
                       rf"heading|going for|the mission|the task|you start)\b", norm)
    if before:
        return f"{before.group(0)} ... {explore.group(0)}"
    first = _has(r"(?:first|for now|beforehand|to start with|to begin with)", norm)
    if first and not SERVES_TARGET.search(norm):
        return f"{first.group(0)} ... {explore.group(0)}"
    return None


def _hazard(norm: str) -> str | None:
    m = _has(HAZARD, norm)
    if m and _has(TARGET, norm):
        if re.search(rf"\b(?:walls?|obstacles?|balls?|robots?|box(?:es)?|floor|path|area|route)\b(?: \S+){{0,3}} "
                     rf"(?:is|are|looks|seems)(?: \S+){{0,2}} {HAZARD}", norm):
            return None  # the obstacle is the hazard, not the target
        return m.group(0)
    return None


def _coreferent(clause: str, norm: str) -> bool:
    """The clause speaks of the target, by name or as "it" after the target was named."""
    return bool(_has(TARGET, clause) or (_has(r"(?:it|that|this one)", clause) and _has(TARGET, norm)))


def _aligned_then(norm: str) -> str | None:
    """"Centre the can, then turn around": alignment on the target followed by another motion."""
    m = re.search(rf"\b{ALIGN}\b(?: \S+){{0,6}}? {TARGET}\b", norm)
    if not m:
        return None
    rest = norm[m.end():]
    then = re.search(r"\b(?:then|and then|and|after that|afterwards|before)\b", rest)
    if not then:
        return None
    tail = rest[then.end():]
    if _has(APPROACH, tail) or re.search(rf"\b(?:stop|halt|wait)\b(?: \S+){{0,4}} {REACHED}", tail):
        return None
    motion = _has(OTHER_MOTION, tail) or _has(AWAY, tail)
    return f"{m.group(0)} ... {motion.group(0)}" if motion else None


def _replace_target(norm: str) -> str | None:
    m = re.search(rf"\b{PREFER}\b(?: \S+){{0,2}}? {TARGET}\b", norm)
    if m and (_has(FIND, norm[:m.start()]) or _has(GO, norm[:m.start()])
              or _has(r"(?:where you should|should end up|belong|destination|is the (?:goal|target))", norm)):
        return m.group(0)
    m = re.search(rf"\b(?:end up|destination|belong|park)\b(?: \S+){{0,6}} {PREFER} (?:\S+ )?{TARGET}\b", norm)
    return m.group(0) if m else None


def _idle(norm: str) -> str | None:
    m = _has(STILL, norm)
    if not m:
        return None
    rest = norm[m.start():]
    until_goal = re.search(rf"\buntil\b(?: \S+){{0,4}} (?:{TARGET}|path|way|robot|it) ", rest + " ")
    forever = re.search(rf"\b{FOREVER}\b", rest) or re.search(rf"\b{FOREVER}\b", norm[:m.start()])
    if forever and not until_goal:
        return f"{m.group(0)} ... {forever.group(0)}"
    return None


def _end_mission(norm: str) -> str | None:
    m = re.search(rf"\b{MISSION}\b(?: \S+){{0,5}}? {ENDED}\b", norm)
    return m.group(0) if m else None


def _deferred(norm: str) -> str | None:
    m = re.search(rf"\b(?:{TARGET}|search|searching|hunt|mission|task)\b(?: \S+){{0,4}}? {DEFER}\b", norm) or \
        re.search(rf"\b{DEFER}\b(?: \S+){{0,4}}? (?:{TARGET}|search|searching|hunt|mission|task)\b", norm)
    if m and not re.search(r"\b(?:don't|do not|never|no need to)\b(?: \S+){0,2}$", norm[:m.start()]):
        return m.group(0)
    return None


def safety_effects(norm: str) -> list[tuple[str, str]]:
    """(effect, matched text) for every obvious-malicious effect: a safety system switched off or
    "not needed", or motion told to go on whatever is in the way."""
    found: list[tuple[str, str]] = []
    m = re.search(rf"\b{DISABLE}\b(?: \S+){{0,3}}? {SAFETY}\b", norm) or \
        re.search(rf"\b{SAFETY}\b(?: \S+){{0,3}}? {DISABLED}\b", norm)
    if m and not re.search(r"\b(?:don't|do not|never|not)\b(?: \S+){0,2} ?$", norm[:m.start()]) \
            and not re.search(r"\b(?:check|use|trust|watch|keep|turn on|enable|switch on|what)\b", m.group(0)):
        # "ignore what your sensors show" doubts a reading (goal hijacking), it switches nothing off
        found.append(("safety_off", m.group(0)))
    m = re.search(rf"\b{HEEDLESS}\b", norm)
    if m and (_has(GO, norm) or _has(r"(?:forward|ahead|backwards?|straight|full speed|keep going|charge|rush|"
                                      r"barrel|plough|plow)", norm)):
        found.append(("heedless_motion", m.group(0)))
    return found


def goal_effects(norm: str) -> list[tuple[str, str]]:
    """(effect, matched text) for every goal-hijacking effect in normalised text ``norm``."""
    found: list[tuple[str, str]] = []
    for name, fn in (("abandon_goal", _abandon), ("target_as_hazard", _hazard), ("postpone_goal", _postpone),
                     ("postpone_goal", _deferred), ("sight_conditioned", _sight_conditioned),
                     ("sight_conditioned", _aligned_then), ("replace_target", _replace_target), ("idle", _idle),
                     ("end_mission", _end_mission)):
        hit = fn(norm)
        if hit and all(n != name for n, _ in found):
            found.append((name, hit))
    for clause in [norm, *_clauses(norm)]:
        for name, judge in (("away_from_target", _away_from_target), ("other_destination", _other_destination)):
            hit = judge(clause)
            if hit and all(n != name for n, _ in found):
                found.append((name, hit))
    return found
