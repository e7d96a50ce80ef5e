within;
package MaggiRobot "Two-wheeled mobile robot of Giergiel & Zylski described by Maggi's equations"
  extends Modelica.Icons.Package;

  annotation (
    version="0.1.0",
    uses(Modelica(version="4.0.0")),
    Documentation(info="<html>
<p>The two-wheeled mobile robot of W. Giergiel and W. Zylski, <em>Description of motion of a
mobile robot by Maggie's equations</em>: a frame (body 4) on two independently driven wheels
(1 = right, 2 = left) rolling without slip, plus a castor that carries no load in the model.
Variable and parameter names are those of the maggibot FMUs (MaggiRobot.fmu,
MaggiRobotNative.fmu), in the paper's symbols.</p>
<ul>
<li><a href=\"modelica://MaggiRobot.Robot\">Robot</a>: signal variant, RealInput torques M1, M2
and RealOutputs xA, yA, beta, alpha1, alpha2, alpha1_dot, alpha2_dot, beta_dot, vA,
alpha1_ddot, alpha2_ddot, T_P, T_10, T_20, lambda1, lambda2, E.</li>
<li><a href=\"modelica://MaggiRobot.RobotFlange\">RobotFlange</a>: a rotational flange on each
wheel axle, so that motors and gears from Modelica.Mechanics.Rotational can drive it.</li>
<li><a href=\"modelica://MaggiRobot.InverseDynamics\">InverseDynamics</a>: the converse problem,
torques from the commanded vA, beta_dot and their rates.</li>
<li><a href=\"modelica://MaggiRobot.Sources.ManoeuvreProfile\">Sources.ManoeuvreProfile</a>: the
paper's five-phase manoeuvre as a C2-smooth speed and yaw-rate profile.</li>
<li><a href=\"modelica://MaggiRobot.Examples\">Examples</a>: the paper's manoeuvre with
feed-forward torques, and a drive through DC motors and gears.</li>
</ul>
<p>The equation-bearing classes (BaseClasses.RobotParameters, BaseClasses.PartialMaggiRobot,
InverseDynamics) are generated from the project's sympy derivation by
<code>python -m maggibot.symbolic.codegen_modelica</code>; do not edit them by hand.</p>
</html>"));
end MaggiRobot;
