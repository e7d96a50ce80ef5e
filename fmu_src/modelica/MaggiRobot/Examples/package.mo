within MaggiRobot;
package Examples "Examples: the paper's manoeuvre and a motor-through-gear drive"
  extends Modelica.Icons.ExamplesPackage;
end Examples;
