within MaggiRobot.Examples;
package Utilities "Utility models of the examples"
  extends Modelica.Icons.UtilitiesPackage;

  model DCMotor
    "Permanent-magnet DC motor: armature resistance, inductance and torque constant (no rotor inertia)"
    import SI = Modelica.Units.SI;
    parameter SI.Resistance Ra = 2 "armature resistance";
    parameter SI.Inductance La = 0.01 "armature inductance";
    parameter SI.ElectricalTorqueConstant k = 0.03 "torque constant (= back-emf constant)";
    Modelica.Blocks.Interfaces.RealInput v(quantity="ElectricPotential", unit="V")
      "armature voltage"
      annotation (Placement(transformation(extent={{-20,-20},{20,20}}, rotation=270, origin={0,120})));
    Modelica.Mechanics.Rotational.Interfaces.Flange_b flange "shaft"
      annotation (Placement(transformation(extent={{90,-10},{110,10}})));
    SI.Current i(start=0, fixed=true) "armature current";
    SI.AngularVelocity w "shaft speed";
    SI.Torque tau "electromagnetic torque";
  equation
    w = der(flange.phi);
    La*der(i) = v - Ra*i - k*w;
    tau = k*i;
    flange.tau = -tau;
    annotation (Documentation(info="<html>
<p>La di/dt = v - Ra i - k w, tau = k i; the rotor inertia is a separate
Modelica.Mechanics.Rotational.Components.Inertia.</p>
</html>"));
  end DCMotor;
end Utilities;
