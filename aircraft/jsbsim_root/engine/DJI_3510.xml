<?xml version="1.0"?>
<!--
  DJI 3510-class outrunner (Matrice 100). DJI publishes no motor constants:
  KV 350 rpm/V is the commonly quoted figure for the 3510 (estimate); the coil
  resistance 0.12 ohm and no-load current 0.5 A are typical of 35 mm stators of
  that KV (estimates). maxvolts is the full-charge 6S voltage (4.2 V x 6): the
  flight control system scales the ESC duty by the battery's terminal voltage
  over this value, so the motor sees duty x battery volts.
  JSBSim's model (FGBrushLessDCMotor, Drela's first-order motor):
  current = (V - rpm / KV) / R, torque = (current - I0) / KV.
-->
<brushless_dc_motor name="DJI 3510">
  <velocityconstant> 350 </velocityconstant>
  <coilresistance> 0.12 </coilresistance>
  <noloadcurrent> 0.5 </noloadcurrent>
  <maxvolts> 25.2 </maxvolts>
</brushless_dc_motor>
