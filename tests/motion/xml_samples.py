"""Behaviour files used by the XML tests."""

from __future__ import annotations

DESIGN_EXAMPLE = """<Behaviour version="1" seed="7">
  <Keyframes name="blink_clip" interpolation="linear">
    <Key t="0"    morph="blink" value="0"/>
    <Key t="0.08" morph="blink" value="1"/>
    <Key t="0.2"  morph="blink" value="0"/>
  </Keyframes>
  <Loop name="main">
    <Sequence>
      <Use name="blink_clip"/>
      <Zero duration="uniform(2, 6)"/>
    </Sequence>
  </Loop>
</Behaviour>
"""

# Every tag of the language at least once (and signals in every signal slot).
CATALOGUE = """<Behaviour version="1" seed="3">
  <Keyframes name="nod" interpolation="cubic">
    <Key t="0"   joint="head" euler="0 0 0"/>
    <Key t="0.3" joint="head" euler="12 0 0"/>
    <Key t="0.7" joint="head" quat="0 0 0 1"/>
    <Key t="0"   root="0 0 0"/>
    <Key t="0.7" root="0 0 0.1"/>
    <Key t="0"   root_euler="0 0 0"/>
    <Key t="0.7" root_euler="0 10 0"/>
  </Keyframes>
  <Keyframes name="smile" interpolation="linear" duration="1.5">
    <Key t="0" morph="happy" value="0"/>
    <Key t="0.5" morph="happy" value="0.8"/>
    <Key t="1" morph="myCustomMorph" value="1"/>
  </Keyframes>
  <Curve name="ramp" times="0 2" values="0 1"/>
  <Const name="half" value="0.5"/>
  <Input name="gaze_yaw" default="5"/>
  <Procedural name="gaze" function="look" joints="neck head" yaw="$gaze_yaw" pitch="$pitch"/>
  <LookAt name="look" target="1 1.6 2" heading="10" head_joints="upperChest neck head">
    <weight><Use name="ramp"/></weight>
  </LookAt>
  <LookAt name="look_expr" target="-1 2 1" root_position="0 0 0.5" mode="expression"/>
  <TimeScale name="slow_nod" factor="0.5"><Use name="nod"/></TimeScale>
  <TimeWarp name="warped">
    <Use name="nod"/>
    <Curve times="0 2" values="0 0.7" interpolation="cubic"/>
  </TimeWarp>
  <TimeOffset name="late_nod" offset="uniform(0.1, 0.3)"><Use name="nod"/></TimeOffset>
  <SubMotion name="nod_part" start="0.1" end="0.5"><Use name="nod"/></SubMotion>
  <Scale name="small_nod" factor="0.5"><Use name="nod"/></Scale>
  <Mask name="head_only" joints="head" morphs="happy" root="TRUE"><Use name="nod"/></Mask>
  <Mask name="no_head" joints="head" exclude="1"><Use name="nod"/></Mask>
  <Reposition name="moved" position="1 0 2" heading="90" maintain_up="false">
    <Use name="nod"/>
  </Reposition>
  <Add name="added"><Use name="nod"/><Use name="smile"/></Add>
  <Subtract name="diff"><Use name="nod"/><Zero/></Subtract>
  <Blend name="blended" weight="$half">
    <Zero duration="1"/>
    <Use name="nod"/>
  </Blend>
  <Blend name="faded">
    <weight><Use name="ramp"/></weight>
    <Zero duration="2"/>
    <Use name="smile"/>
  </Blend>
  <MultiBlend name="multi">
    <Use name="nod" weight="2"/>
    <Use name="smile" weight="$ramp"/>
    <Zero weight="normal(1, 0.1)"/>
  </MultiBlend>
  <Override name="over"><Use name="nod"/><Use name="smile"/></Override>
  <Loop name="blinks" count="3" smooth="0.1">
    <Sequence blend="0.05">
      <Use name="smile"/>
      <Zero duration="uniform(0.5, 1.5)"/>
    </Sequence>
  </Loop>
  <Choice name="utterances" default="idle" blend="0.2">
    <Zero name="idle" duration="1"/>
    <Use name="nod"/>
    <Use name="smile"/>
  </Choice>
  <Loop name="random_smiles">
    <RandomChoice blend="0.1">
      <Zero duration="uniform(0.5, 1)" p="3"/>
      <Use name="smile" p="1"/>
    </RandomChoice>
  </Loop>
  <FSM name="posture" initial="upright" blend="0.3">
    <State name="upright"><Zero duration="1"/></State>
    <State name="lean"><Use name="slow_nod"/></State>
    <Transition from="upright" to="lean" on="lean"/>
    <Transition from="*" to="upright" on="straighten"/>
  </FSM>
  <MotionGraph name="graph" threshold="20" blend="0.2" mode="random" min_gap="0.3">
    <Use name="nod"/>
    <Use name="slow_nod"/>
  </MotionGraph>
  <PCA name="style" components="2" weights="1.5">
    <Use name="nod"/>
    <Use name="slow_nod"/>
  </PCA>
  <PCA name="style_live">
    <weights><Curve times="0 1" values="0 0 1 1" width="2"/></weights>
    <Use name="nod"/>
    <Use name="smile"/>
  </PCA>
  <Override name="main">
    <Use name="utterances"/>
    <Use name="gaze"/>
    <Use name="posture"/>
    <Use name="random_smiles"/>
    <Use name="graph"/>
    <Use name="multi"/>
  </Override>
</Behaviour>
"""
