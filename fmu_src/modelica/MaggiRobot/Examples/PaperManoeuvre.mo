within MaggiRobot.Examples;
model PaperManoeuvre
  "The paper's manoeuvre: feed-forward torques from the inverse dynamics drive the robot"
  extends Modelica.Icons.Example;
  MaggiRobot.Sources.ManoeuvreProfile profile "commanded vA, beta_dot and their rates"
    annotation (Placement(transformation(extent={{-80,-10},{-60,10}})));
  MaggiRobot.InverseDynamics inverse(
    m1=robot.m1, m2=robot.m2, m4=robot.m4, r=robot.r, l1=robot.l1, l2=robot.l2,
    Iz1=robot.Iz1, Iz2=robot.Iz2, Ix1=robot.Ix1, Ix2=robot.Ix2, Iz4=robot.Iz4,
    N1=robot.N1, N2=robot.N2, f1=robot.f1, f2=robot.f2,
    rolling_model=robot.rolling_model, rolling_eps=robot.rolling_eps)
    "the converse problem, with the robot's parameters"
    annotation (Placement(transformation(extent={{-30,-10},{-10,10}})));
  MaggiRobot.Robot robot "the robot (paper's parameters)"
    annotation (Placement(transformation(extent={{20,-10},{40,10}})));
equation
  connect(profile.vA, inverse.vA);
  connect(profile.vA_dot, inverse.vA_dot);
  connect(profile.beta_dot, inverse.beta_dot);
  connect(profile.beta_ddot, inverse.beta_ddot);
  connect(inverse.M1, robot.M1);
  connect(inverse.M2, robot.M2);
  annotation (
    experiment(StopTime=21.471975511965978, Interval=0.01, Tolerance=1e-10),
    Documentation(info="<html>
<p>The paper's Section 3: start-up to 0.3 m/s, a straight, a 90 degree left arc of radius 2 m
entered and left through curvature ramps, a straight and braking. The torques come from
<a href=\"modelica://MaggiRobot.InverseDynamics\">InverseDynamics</a> (no feedback), so the
robot follows the commanded path up to the integration error: at the end it stands at
xA = yA = 3.3508 m, facing beta = 90 degrees.
Compare robot.T_P, robot.T_10, robot.T_20 with the paper's Fig. 4.</p>
</html>"));
end PaperManoeuvre;
