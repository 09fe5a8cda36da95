<?xml version="1.0" encoding="utf-8"?>
<!-- Ada's behaviour: idle breathing and weight shifts, with the automatic behaviours of a
     listener: she keeps a conversational distance and faces the participant (Proxemics),
     answers their posture shifts (Posture), nods while they speak (Nod), looks at them more
     while listening than while speaking (Gaze), blinks and smiles. The wizard's utterances
     play in the <Utterances> layer at the top; the desk lays its clips over the tree.
     Inputs: participant.position, participant.present, participant.speaking,
     participant.posture_shift, character.speaking, character.root, character.heading_deg
     (fed by the desk or `woz-app simulate`). -->
<Behaviour version="1" seed="7">
  <Keyframes name="idle" src="clips/idle.clip.json"/>
  <Utterances name="main">
    <Add>
      <Proxemics name="proxemics" target_distance="1.2">
        <Keyframes src="clips/step_forward.clip.json"/>
        <Keyframes src="clips/step_back.clip.json"/>
        <Keyframes src="clips/turn_left.clip.json"/>
        <Keyframes src="clips/turn_right.clip.json"/>
      </Proxemics>
      <Loop><Use name="idle"/></Loop>
      <Posture name="posture">
        <Keyframes src="clips/posture_weight_left.clip.json"/>
        <Keyframes src="clips/posture_weight_right.clip.json"/>
        <Keyframes src="clips/posture_hands_clasped.clip.json"/>
      </Posture>
      <Nod name="nod"><Keyframes src="clips/nod_small.clip.json"/></Nod>
      <Gaze name="gaze" eye_position="0 1.578 0.0555"/>
      <Blink name="blink" gaze_shift_deg="15"/>
      <Smile name="smile"/>
      <!-- Named events: buttons on the desk's Events panel. -->
      <Choice name="reactions" default="none" blend="0.3">
        <Zero name="none" duration="1"/>
        <Mask name="nod_yes" joints="neck head">
          <Keyframes src="clips/nod_big.clip.json"/>
        </Mask>
        <Mask name="shake_no" joints="neck head">
          <Keyframes src="clips/head_shake.clip.json"/>
        </Mask>
      </Choice>
    </Add>
  </Utterances>
</Behaviour>
