<?xml version="1.0" encoding="utf-8"?>
<!-- Ada's default behaviour: breathe and shift weight, blink every 2-6 s. -->
<Behaviour version="1" seed="7">
  <Keyframes name="idle" src="clips/idle.clip.json"/>
  <Keyframes name="blink" src="clips/blink.clip.json"/>
  <Loop name="blinking">
    <Sequence>
      <Zero duration="uniform(2, 6)"/>
      <Use name="blink"/>
    </Sequence>
  </Loop>
  <Add name="main">
    <Loop>
      <Use name="idle"/>
    </Loop>
    <Mask morphs="blink">
      <Use name="blinking"/>
    </Mask>
  </Add>
</Behaviour>
