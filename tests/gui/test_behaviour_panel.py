"""The behaviour panel against a fake runtime: switches, spin boxes, refusals, refresh."""

from __future__ import annotations

import pytest
from PySide6.QtCore import QPoint, Qt

from tests.gui.fake_runtime import FakeRuntime
from woz_app.behaviour.automatic import ParameterSpec
from woz_app.gui.behaviour_panel import BehaviourPanel, spin_decimals

pytestmark = [pytest.mark.gui]


def click(qtbot, box) -> None:
    """Click a check box on its indicator (its centre may lie past the text)."""
    qtbot.mouseClick(box, Qt.MouseButton.LeftButton, pos=QPoint(8, box.height() // 2))


@pytest.fixture
def rig(qtbot):
    runtime = FakeRuntime()
    clock = [12.5]
    panel = BehaviourPanel(runtime, now=lambda: clock[0])
    qtbot.addWidget(panel)
    panel.resize(300, 500)
    panel.show()
    qtbot.waitExposed(panel)
    return runtime, panel


def test_one_group_per_behaviour_in_order_with_its_controls(rig):
    runtime, panel = rig
    assert list(panel.groups) == ["blink", "proxemics", "nod"]
    assert set(panel.switches) == {"blink.enabled", "proxemics.enabled", "nod.enabled"}
    assert set(panel.spins) == {
        "blink.rate_per_min",
        "blink.double_share",
        "proxemics.target_distance",
        "nod.probability",
    }
    assert all(box.isChecked() for box in panel.switches.values())
    spin = panel.spins["proxemics.target_distance"]
    assert (spin.minimum(), spin.maximum(), spin.singleStep()) == (0.5, 3.0, 0.05)
    assert spin.suffix() == " m" and spin.decimals() == 2 and spin.value() == 1.2
    assert "Distance kept" in spin.toolTip()
    assert panel.spins["blink.rate_per_min"].suffix() == " /min"
    assert panel.spins["nod.probability"].suffix() == ""
    assert runtime.calls == []  # building sets nothing


def test_the_switch_turns_a_behaviour_off_and_on(rig, qtbot):
    runtime, panel = rig
    box = panel.switches["blink.enabled"]
    click(qtbot, box)
    assert runtime.calls == [("blink.enabled", 0.0, 12.5)]
    assert runtime.values["blink.enabled"] == 0.0
    assert not box.isChecked() and panel.groups["blink"].title() == "blink (off)"
    box.setFocus()
    qtbot.keyClick(box, Qt.Key.Key_Space)  # keyboard alone
    assert runtime.calls[-1] == ("blink.enabled", 1.0, 12.5)
    assert box.isChecked() and panel.groups["blink"].title() == "blink"


def test_spin_box_arrows_and_typing_set_the_parameter(rig, qtbot):
    runtime, panel = rig
    spin = panel.spins["proxemics.target_distance"]
    spin.setFocus()
    qtbot.keyClick(spin, Qt.Key.Key_Up)
    assert runtime.calls[-1][0] == "proxemics.target_distance"
    assert runtime.calls[-1][1] == pytest.approx(1.25)
    spin.selectAll()
    qtbot.keyClicks(spin, "2.4")
    assert len(runtime.calls) == 1  # nothing is sent while typing
    qtbot.keyClick(spin, Qt.Key.Key_Return)
    assert runtime.calls[-1] == ("proxemics.target_distance", pytest.approx(2.4), 12.5)
    assert runtime.values["proxemics.target_distance"] == pytest.approx(2.4)
    assert spin.value() == pytest.approx(2.4)


def test_a_refused_value_is_shown_and_the_control_reverts(rig, qtbot):
    runtime, panel = rig
    shown = []
    panel.error_shown.connect(shown.append)
    runtime.refuse.add("nod.probability")
    spin = panel.spins["nod.probability"]
    spin.setFocus()
    qtbot.keyClick(spin, Qt.Key.Key_Up)
    assert runtime.calls[-1][0] == "nod.probability"
    assert spin.value() == pytest.approx(0.3)  # back to the runtime's value
    assert "cannot be changed" in panel.error_label.text()
    assert shown == [panel.error_label.text()]

    runtime.refuse.add("blink.enabled")
    click(qtbot, panel.switches["blink.enabled"])
    assert panel.switches["blink.enabled"].isChecked()  # still on, as the runtime says
    assert len(shown) == 2

    runtime.refuse.clear()
    qtbot.keyClick(spin, Qt.Key.Key_Up)  # a later success clears the message
    assert panel.error_label.text() == ""


def test_an_out_of_range_parameter_error_names_the_range(qtbot):
    # the runtime's range is narrower than the spin box can know about (a stale spec)
    runtime = FakeRuntime()
    panel = BehaviourPanel(runtime)
    qtbot.addWidget(panel)
    runtime.specs["nod"] = (
        runtime.specs["nod"][0],
        ParameterSpec("probability", "Nod chance", 0.0, 0.2, 0.1, "", 0.05),
    )
    assert not panel.set_value("nod.probability", 0.9)
    assert "between 0 and 0.2" in panel.error_label.text()
    assert runtime.calls[-1] == ("nod.probability", 0.9, None)  # no clock: the runtime's t


def test_refresh_shows_values_changed_elsewhere(rig):
    runtime, panel = rig
    runtime.values["blink.rate_per_min"] = 24.0
    runtime.values["nod.enabled"] = 0.0
    panel.refresh()
    assert panel.spins["blink.rate_per_min"].value() == 24.0
    assert not panel.switches["nod.enabled"].isChecked()
    assert panel.groups["nod"].title() == "nod (off)"
    assert runtime.calls == []  # showing a value does not send it back


def test_refresh_leaves_a_box_being_typed_in_alone(rig, qtbot):
    runtime, panel = rig
    spin = panel.spins["blink.rate_per_min"]
    spin.setFocus()
    spin.selectAll()
    qtbot.keyClicks(spin, "3")
    runtime.values["blink.rate_per_min"] = 20.0
    panel.refresh()
    assert spin.text().startswith("3")  # the wizard's typing survives
    qtbot.keyClick(spin, Qt.Key.Key_Return)
    assert runtime.calls[-1][:2] == ("blink.rate_per_min", 3.0)
    assert spin.value() == 3.0


def test_refresh_rebuilds_when_the_tree_changes(rig):
    runtime, panel = rig
    del runtime.specs["nod"]
    panel.refresh()
    assert list(panel.groups) == ["blink", "proxemics"]
    assert "nod.probability" not in panel.spins


def test_an_empty_tree_says_so(qtbot):
    panel = BehaviourPanel(FakeRuntime(specs={}))
    qtbot.addWidget(panel)
    assert not panel.groups
    texts = [w.text() for w in panel.findChildren(type(panel.error_label))]
    assert any("no automatic behaviours" in t for t in texts)


def test_tab_reaches_every_control_in_order(rig):
    _, panel = rig
    order = [
        "blink.enabled",
        "blink.rate_per_min",
        "blink.double_share",
        "proxemics.enabled",
        "proxemics.target_distance",
        "nod.enabled",
        "nod.probability",
    ]
    # Tab follows the focus chain: the named controls that take Tab focus, from the first
    widget = panel.switches["blink.enabled"]
    reached = []
    for _ in range(200):
        name = widget.accessibleName()
        if name and widget.focusPolicy() & Qt.FocusPolicy.TabFocus and name not in reached:
            reached.append(name)
        widget = widget.nextInFocusChain()
        if widget is panel.switches["blink.enabled"]:
            break
    assert reached == order


@pytest.mark.parametrize(
    ("step", "minimum", "maximum", "decimals"),
    [
        (1.0, 0.0, 60.0, 0),
        (0.1, 0.0, 1.0, 1),
        (0.05, 0.5, 3.0, 2),
        (0.25, 0.0, 2.0, 2),
        (1.0, 0.0, 1.5, 1),
        (1e-6, 0.0, 1.0, 4),
    ],
)
def test_decimals_show_the_step_and_range_exactly(step, minimum, maximum, decimals):
    spec = ParameterSpec("x", "", minimum, maximum, minimum, "", step)
    assert spin_decimals(spec) == decimals
