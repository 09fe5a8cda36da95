"""Schema entries of sequencing, loops, choices, the motion graph, PCA and ``<Use>``."""

from __future__ import annotations

from typing import Any

from woz_app.motion.base import Motion
from woz_app.motion.choice import FSM, Choice, RandomChoice, State, Transition
from woz_app.motion.loop import Loop
from woz_app.motion.motion_graph import MotionGraph, find_transitions
from woz_app.motion.pca import PCA, PCAModel
from woz_app.motion.sequence import Sequence
from woz_app.motion.signals import Signal
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Children, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import (
    BOOL,
    FLOAT_LIST,
    NAME,
    NONNEG,
    POSITIVE,
    POSITIVE_INT,
    ValueKind,
    ValueSyntaxError,
    enum_kind,
    shown,
)

__all__ = ["CHOICE_SPECS", "USE"]

MOTIONS = Children(1, None, doc="one or more motions")


def _child_name(node: Node) -> str | None:
    value = node.values.get("name")
    return None if value is None else str(value)


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueSyntaxError(f"{shown(text)} is not a number") from None
    if not 0.0 < value <= 1.0:
        raise ValueSyntaxError(f"{shown(text)} must be in (0, 1]")
    return value


def _state_ref(text: str) -> str:
    if text == "*":
        return text
    return str(NAME.parse(text))


FRACTION = ValueKind("fraction", "a number in (0, 1]", _fraction)
STATE_REF = ValueKind("state", "a state name or *", _state_ref)


# ---------------------------------------------------------------------- sequence, loop
SEQUENCE = TagSpec(
    "Sequence",
    "motion",
    "sequence",
    "Its children one after another.  With `blend` > 0 each junction cross-fades over `blend` "
    "seconds (smoothstep) and the next child starts that much early: duration "
    "Σd − (n−1)·blend.",
    attrs=(
        Attr("blend", NONNEG, "cross-fade at each junction", default=0.0, units="s", once=True),
    ),
    children=MOTIONS,
    example="""<Sequence name="blink_then_rest">
  <Use name="blink_clip"/>
  <Zero duration="uniform(2, 6)"/>
</Sequence>""",
    build=lambda b, n: Sequence(b.children(n), b.fixed(n, "blend"), name=n.name),
)

LOOP = TagSpec(
    "Loop",
    "motion",
    "sequence",
    "Repeats its child `count` times, or forever without it (duration inf).  Random parameters "
    "inside (`uniform(…)`, `normal(…)`) and random choices are re-drawn at every cycle.  "
    "`smooth` cross-fades each wrap.",
    attrs=(
        Attr("count", POSITIVE_INT, "number of cycles (default: forever)"),
        Attr(
            "smooth",
            NONNEG,
            "cross-fade at each wrap (0: hard wrap)",
            default=0.0,
            units="s",
            once=True,
        ),
        Attr("accumulate_root", BOOL, "each cycle starts where the last ended", default=False),
    ),
    children=Children(1, 1, doc="one motion"),
    example='<Loop name="main"><Use name="blink_then_rest"/></Loop>',
    build=lambda b, n: Loop(
        b.children(n)[0],
        n.get("count"),
        b.fixed(n, "smooth"),
        accumulate_root=bool(n.get("accumulate_root")),
        name=n.name,
    ),
)


# ---------------------------------------------------------------------- choices
def _motion_children(node: Node) -> list[Node]:
    return [c for c in node.children if c.spec.produces != "part"]


def _check_choice(node: Node) -> None:
    names: dict[str, Node] = {}
    for child in node.children:
        name = _child_name(child)
        if name is None:
            raise SpecError(
                "every child of <Choice> needs a name (the event that selects it)", "name", child
            )
        if name in names:
            raise SpecError(f"two children named {shown(name)}", "name", child)
        names[name] = child
    default = node.values.get("default")
    if default is not None and default not in names:
        raise SpecError(
            f"default {shown(default)} is not one of the children ({', '.join(names)})", "default"
        )


CHOICE = TagSpec(
    "Choice",
    "motion",
    "choice",
    "Named children; the event naming a child cross-fades into it from its start, and when "
    "such a one-shot ends the choice returns to `default` (the first child if not given).  "
    "Unbounded.",
    attrs=(
        Attr("default", NAME, "the idle child's name (default: the first child)"),
        Attr("blend", NONNEG, "cross-fade on every switch", default=0.5, units="s", once=True),
        Attr("accumulate_root", BOOL, "new children start where the root is", default=False),
    ),
    children=Children(1, None, doc="one or more named motions"),
    example="""<Choice name="idle_or_nod" default="idle" blend="0.4">
  <Zero name="idle" duration="1"/>
  <Use name="nod"/>
</Choice>""",
    build=lambda b, n: Choice(
        b.children(n),
        n.get("default"),
        b.fixed(n, "blend"),
        accumulate_root=bool(n.get("accumulate_root")),
        name=n.name,
    ),
    check=_check_choice,
)


def _build_random_choice(b: Builder, n: Node) -> Motion:
    p = [float(x) for x in b.per_child(n, "p")]
    return RandomChoice(b.children(n), p, b.fixed(n, "blend"), name=n.name)


RANDOM_CHOICE = TagSpec(
    "RandomChoice",
    "motion",
    "choice",
    "Picks one child at each restart (each cycle of an enclosing Loop) with probability "
    "proportional to its per-child `p`; an event naming a child forces the next pick.",
    attrs=(Attr("blend", NONNEG, "cross-fade into a new pick", default=0.0, units="s", once=True),),
    children=MOTIONS,
    child_attrs=(Attr("p", NONNEG, "this child's relative probability", default=1.0),),
    example="""<Loop name="smiles">
  <RandomChoice blend="0.3">
    <Zero duration="uniform(3, 8)" p="3"/>
    <Use name="smile" p="1"/>
  </RandomChoice>
</Loop>""",
    build=_build_random_choice,
)


STATE = TagSpec(
    "State",
    "part",
    "choice",
    "A state of an FSM: its name and the motion that loops while it is active.",
    attrs=(Attr("name", NAME, "state name (unique in its FSM)", required=True),),
    children=Children(1, 1, doc="one motion"),
)

TRANSITION = TagSpec(
    "Transition",
    "part",
    "choice",
    "An FSM edge: on event `on` in state `from` (`*`: any state) go to state `to`.",
    attrs=(
        Attr("from", STATE_REF, "source state or *", required=True),
        Attr("to", NAME, "target state", required=True),
        Attr("on", NAME, "event name", required=True),
    ),
)


def _check_fsm(node: Node) -> None:
    states: dict[str, Node] = {}
    for child in node.children:
        if child.tag == "State":
            name = str(child.values["name"])
            if name in states:
                raise SpecError(
                    f"two states named {shown(name)} (the other on line {states[name].line})",
                    "name",
                    child,
                )
            states[name] = child
    if not states:
        raise SpecError("an <FSM> needs at least one <State>")
    for child in node.children:
        if child.tag == "Transition":
            for attr in ("from", "to"):
                ref = str(child.values[attr])
                if ref not in states and not (attr == "from" and ref == "*"):
                    raise SpecError(
                        f"no state named {shown(ref)} (states: {', '.join(states)})", attr, child
                    )
    initial = node.values.get("initial")
    if initial is not None and initial not in states:
        raise SpecError(f"no state named {shown(initial)} (states: {', '.join(states)})", "initial")


def _build_fsm(b: Builder, n: Node) -> Motion:
    states = [
        State(str(c.values["name"]), b.motion(c.children[0]))
        for c in n.children
        if c.tag == "State"
    ]
    transitions = [
        Transition(str(c.values["from"]), str(c.values["to"]), str(c.values["on"]))
        for c in n.children
        if c.tag == "Transition"
    ]
    return FSM(
        states,
        transitions,
        n.get("initial"),
        b.fixed(n, "blend"),
        accumulate_root=bool(n.get("accumulate_root")),
        name=n.name,
    )


FSM_SPEC = TagSpec(
    "FSM",
    "motion",
    "choice",
    "A finite-state machine: `<State name>` children each holding the motion that loops "
    "while the state is active, and `<Transition from to on>` edges; an event with a "
    "transition from the current state cross-fades to the target state.  Unbounded.",
    attrs=(
        Attr("initial", NAME, "the starting state (default: the first)"),
        Attr("blend", NONNEG, "cross-fade on each transition", default=0.5, units="s", once=True),
        Attr("accumulate_root", BOOL, "new states start where the root is", default=False),
    ),
    children=Children(
        1, None, frozenset({"State", "Transition"}), "<State> and <Transition> elements"
    ),
    example="""<FSM name="posture" initial="upright" blend="0.8">
  <State name="upright"><Zero duration="1"/></State>
  <State name="lean"><Use name="lean_clip"/></State>
  <Transition from="upright" to="lean" on="lean"/>
  <Transition from="*" to="upright" on="straighten"/>
</FSM>""",
    build=_build_fsm,
    check=_check_fsm,
)


# ---------------------------------------------------------------------- analysis
def _build_graph(b: Builder, n: Node) -> Motion:
    clips = b.children(n)
    params: dict[str, Any] = {
        "threshold": float(n.get("threshold")),
        "blend": float(n.get("blend")),
        "window": float(n.get("window")),
        "rate": float(n.get("rate")),
        "min_gap": float(n.get("min_gap")),
    }
    key = id(n)
    transitions = b.cache.get(key)
    if transitions is None:
        b.check_analysis(n, clips, params["rate"])
        transitions = tuple(find_transitions(clips, **params))
        b.cache[key] = transitions
    return MotionGraph(
        clips,
        mode=str(n.get("mode")),
        accumulate_root=bool(n.get("accumulate_root")),
        transitions=transitions,
        layout=b.layout,
        name=n.name,
        **params,
    )


MOTION_GRAPH = TagSpec(
    "MotionGraph",
    "motion",
    "analysis",
    "A motion graph built from its clip children: frames whose windowed RMS joint-angle "
    "distance is a local minimum below `threshold` become transitions (cross-faded over "
    '`blend`).  `mode="random"` walks at random; `mode="event"` stays in a clip until an '
    "event names another clip and then takes the shortest route there (in both modes an event "
    "naming a clip routes there).  Unbounded.",
    attrs=(
        Attr("threshold", POSITIVE, "largest distance of a transition", default=10.0, units="deg"),
        Attr("blend", NONNEG, "cross-fade of a transition", default=0.3, units="s"),
        Attr(
            "mode", enum_kind(("random", "event")), "random walk or event-driven", default="random"
        ),
        Attr("window", NONNEG, "distance window", default=0.2, units="s"),
        Attr("rate", POSITIVE, "analysis sampling rate", default=20.0, units="Hz"),
        Attr("min_gap", NONNEG, "shortest jump within one clip", default=0.5, units="s"),
        Attr(
            "accumulate_root",
            BOOL,
            "a clip entered by a transition starts where the root is",
            default=True,
        ),
    ),
    children=Children(1, None, doc="one or more (named) clips with finite duration"),
    example="""<MotionGraph name="idle_graph" threshold="8" blend="0.4">
  <Keyframes name="idle_a" src="clips/idle_a.clip.json"/>
  <Keyframes name="idle_b" src="clips/idle_b.clip.json"/>
</MotionGraph>""",
    build=_build_graph,
)


def _check_pca(node: Node) -> None:
    if "components" in node.values and "variance" in node.values:
        raise SpecError("give components= or variance=, not both", "variance")


def _build_pca(b: Builder, n: Node) -> Motion:
    key = id(n)
    model = b.cache.get(key)
    clips = b.children(n)
    if model is None:
        b.check_analysis(n, clips, float(n.get("rate")))
        model = PCAModel.fit(
            clips,
            components=n.get("components"),
            variance=n.get("variance"),
            rate=float(n.get("rate")),
        )
        b.cache[key] = model
    given: Any = b.value_or_signal(n.get("weights")) if n.has("weights") else ()
    weights: list[float] | Signal
    if isinstance(given, Signal):
        weights = given
    else:
        if len(given) > model.n_components:
            raise SpecError(
                f"{len(given)} weights but the analysis kept {model.n_components} component(s)",
                "weights",
            )
        weights = [float(w) for w in given]
    duration = n.get("duration")
    return PCA(
        model,
        weights,
        duration=None if duration is None else float(duration),
        layout=b.layout,
        name=n.name,
    )


PCA_SPEC = TagSpec(
    "PCA",
    "motion",
    "analysis",
    "Principal components of its clip children in log-map space; the motion is the pose "
    "mean + Σ wᵢ·σᵢ·PCᵢ (exp-mapped back), so a weight of 1 is one standard deviation along "
    "that component.  `weights` is a list of numbers, or a vector signal (`$name` or a "
    "`<weights>` child).  Joints and morphs only (the root is left undefined).",
    attrs=(
        Attr("weights", FLOAT_LIST, "component weights in standard deviations", signal=True),
        Attr("components", POSITIVE_INT, "number of components to keep"),
        Attr("variance", FRACTION, "keep components explaining this fraction (default 0.95)"),
        Attr("rate", POSITIVE, "analysis sampling rate", default=20.0, units="Hz"),
        Attr(
            "duration", NONNEG, "length (default: the weight signal's, else unbounded)", units="s"
        ),
    ),
    children=Children(1, None, doc="one or more clips with finite duration"),
    example="""<PCA name="style" components="2" weights="1.5 -0.5">
  <Keyframes src="clips/idle_a.clip.json"/>
  <Keyframes src="clips/idle_b.clip.json"/>
</PCA>""",
    build=_build_pca,
    check=_check_pca,
)

USE = TagSpec(
    "Use",
    "motion",
    "reference",
    "A fresh, independent copy of the definition `name` (a motion or a signal; its state is "
    "not shared).  Any named element in the file may be used, nested ones included.",
    attrs=(Attr("name", NAME, "the definition to copy", required=True),),
    example='<Use name="nod"/>',
)

CHOICE_SPECS: tuple[TagSpec, ...] = (
    SEQUENCE,
    LOOP,
    CHOICE,
    RANDOM_CHOICE,
    FSM_SPEC,
    STATE,
    TRANSITION,
    MOTION_GRAPH,
    PCA_SPEC,
    USE,
)
