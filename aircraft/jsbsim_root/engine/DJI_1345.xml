<?xml version="1.0"?>
<!--
  DJI 1345 propeller: 13 x 4.5 in, two blades. No measured data were found for
  it; the coefficients are a regression fitted to APC propellers at the same
  pitch/diameter ratio (0.346), as collected in the project's airframe notes
  (docs/aircraft.md cites them): static CT 0.0898, CP 0.0295, both versus the
  advance ratio J = V / (n D).
  JSBSim holds the last value outside the table and uses J = 0 when descending
  (no vortex-ring state, no blade flapping: the rotor drag is modelled in the
  aircraft's aerodynamics instead).
  Inertia about the shaft: blade pair about 14 g over 0.330 m as a slender rod,
  (1/12) 0.014 0.330^2 = 1.27e-4 kg m2, plus the motor's rotating bell (about
  35 g at 20 mm, 1.4e-5 kg m2): 1.4e-4 kg m2 (estimate). It sets the spin-up
  time constant, about 20 ms at hover with the motor above.
-->
<propeller name="DJI 1345" version="1.1">
  <ixx unit="KG*M2"> 1.4e-4 </ixx>
  <diameter unit="IN"> 13.0 </diameter>
  <numblades> 2 </numblades>
  <constspeed> 0 </constspeed>

  <table name="C_THRUST" type="internal">
    <tableData>
      0.00   0.0898
      0.12   0.0795
      0.20   0.0700
      0.32   0.0521
      0.40   0.0377
      0.48   0.0214
      0.56   0.0034
      0.60  -0.0063
    </tableData>
  </table>

  <table name="C_POWER" type="internal">
    <tableData>
      0.00   0.0295
      0.12   0.0313
      0.20   0.0305
      0.32   0.0263
      0.40   0.0216
      0.48   0.0153
      0.56   0.0074
      0.60   0.0028
    </tableData>
  </table>
</propeller>
