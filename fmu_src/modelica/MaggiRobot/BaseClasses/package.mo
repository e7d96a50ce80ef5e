within MaggiRobot;
package BaseClasses "Partial classes: parameters and the equations of motion"
  extends Modelica.Icons.BasesPackage;
  annotation (Documentation(info="<html>
<p>The partial classes the robot models extend. Both files are generated from the sympy
derivation (<code>maggibot.symbolic.codegen_modelica</code>).</p>
</html>"));
end BaseClasses;
