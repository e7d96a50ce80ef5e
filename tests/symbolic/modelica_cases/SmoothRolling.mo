within;
model SmoothRolling
  "Test case (tests/test_modelica.py): asymmetric robot, smooth rolling model, moving start"
  MaggiRobot.Robot robot(m1=1.2, m2=1.9, Iz2=0.009, Ix1=0.002, l2=-0.03, N1=28, f2=0.012,
    rolling_model=1, rolling_eps=0.2, xA_0=0.5, yA_0=-0.2, beta_0=0.3, alpha1_0=0.1,
    alpha1_dot_0=1.0, alpha2_dot_0=-0.5) "the robot under test";
equation
  robot.M1 = 0.2*sin(3*time);
  robot.M2 = -0.1 + 0.3*sin(time);
  annotation (uses(Modelica(version="4.0.0"), MaggiRobot(version="0.1.0")));
end SmoothRolling;
