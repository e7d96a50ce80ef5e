within MaggiRobot.Sources;
block ManoeuvreProfile
  "The paper's manoeuvre: start-up, straight, arc, straight, braking as a C2-smooth vA, beta_dot profile"
  import SI = Modelica.Units.SI;
  import Modelica.Constants.pi;

  parameter SI.Velocity v_cruise = 0.3 "cruising forward speed of A (maggibot.numerics.manoeuvre: vA)"
    annotation (Dialog(group="Path"));
  parameter SI.Length R = 2 "radius of the arc" annotation (Dialog(group="Path"));
  parameter SI.Angle turn_angle(displayUnit="deg") = pi/2
    "angle turned on the arc (0 = no turn; maggibot.numerics.manoeuvre: turn_deg, in degrees)"
    annotation (Dialog(group="Path"));
  parameter Boolean left = true "true: turn left (counter-clockwise), false: turn right"
    annotation (Dialog(group="Path"));
  parameter SI.Time t_startup = 2 "duration of the start-up" annotation (Dialog(group="Timing"));
  parameter SI.Time t_straight1 = 3 "duration of the first straight" annotation (Dialog(group="Timing"));
  parameter SI.Time t_ramp = 1 "duration of each curvature ramp into and out of the arc"
    annotation (Dialog(group="Timing"));
  parameter SI.Time t_straight2 = 3 "duration of the second straight" annotation (Dialog(group="Timing"));
  parameter SI.Time t_brake = 2 "duration of the braking" annotation (Dialog(group="Timing"));

  final parameter Boolean turn = turn_angle > 0 "whether the manoeuvre has an arc";
  final parameter SI.Time t_arc = if turn then turn_angle*R/v_cruise - t_ramp else 0
    "duration of the constant-curvature part of the arc";
  final parameter SI.Time t_a = t_startup + t_straight1 "start of the arc entry";
  final parameter SI.Time t_b = t_a + (if turn then t_ramp else 0) "start of the arc";
  final parameter SI.Time t_c = t_b + t_arc "start of the arc exit";
  final parameter SI.Time t_d = t_c + (if turn then t_ramp else 0) "end of the arc exit";
  final parameter SI.Time t_3 = t_d + t_straight2 "start of the braking";
  final parameter SI.Time duration = t_3 + t_brake "duration of the manoeuvre";
  final parameter Real kappa_max(unit="1/m") = if not turn then 0 elseif left then 1/R else -1/R
    "curvature on the arc";

  Modelica.Blocks.Interfaces.RealOutput vA(quantity="Velocity", unit="m/s")
    "forward speed of the axle midpoint A"
    annotation (Placement(transformation(extent={{100,35},{120,55}})));
  Modelica.Blocks.Interfaces.RealOutput vA_dot(quantity="Acceleration", unit="m/s2") "rate of vA"
    annotation (Placement(transformation(extent={{100,5},{120,25}})));
  Modelica.Blocks.Interfaces.RealOutput beta_dot(quantity="AngularVelocity", unit="rad/s") "yaw rate"
    annotation (Placement(transformation(extent={{100,-25},{120,-5}})));
  Modelica.Blocks.Interfaces.RealOutput beta_ddot(quantity="AngularAcceleration", unit="rad/s2")
    "rate of beta_dot"
    annotation (Placement(transformation(extent={{100,-55},{120,-35}})));

protected
  Real u "phase of the speed step (0 at rest, 1 cruising)";
  Real u_dot(unit="1/s") "rate of u";
  Real w "phase of the curvature step (0 straight, 1 on the arc)";
  Real w_dot(unit="1/s") "rate of w";
  Real kappa(unit="1/m") "path curvature";
  Real kappa_dot(unit="1/(m.s)") "rate of the path curvature";

equation
  assert(v_cruise > 0 and R > 0 and t_startup > 0 and t_brake > 0,
    "manoeuvre: v_cruise, R, t_startup and t_brake must be > 0");
  assert(not turn or t_ramp > 0, "manoeuvre: t_ramp must be > 0 for a turn");
  assert(not turn or t_arc >= 0, "manoeuvre: turn_angle too small for the curvature ramps");
  u = if time < t_startup then time/t_startup elseif time < t_3 then 1
    elseif time < duration then 1 - (time - t_3)/t_brake else 0;
  u_dot = if time < t_startup then 1/t_startup elseif time < t_3 then 0
    elseif time < duration then -1/t_brake else 0;
  w = if not turn or time < t_a then 0 elseif time < t_b then (time - t_a)/t_ramp
    elseif time < t_c then 1 elseif time < t_d then 1 - (time - t_c)/t_ramp else 0;
  w_dot = if not turn or time < t_a then 0 elseif time < t_b then 1/t_ramp
    elseif time < t_c then 0 elseif time < t_d then -1/t_ramp else 0;
  // quintic smooth step S(s) = s^3 (10 - 15 s + 6 s^2), S'(s) = 30 s^2 (1 - s)^2
  vA = v_cruise*u^3*(10 - 15*u + 6*u^2);
  vA_dot = v_cruise*30*u^2*(1 - u)^2*u_dot;
  kappa = kappa_max*w^3*(10 - 15*w + 6*w^2);
  kappa_dot = kappa_max*30*w^2*(1 - w)^2*w_dot;
  beta_dot = vA*kappa;
  beta_ddot = vA_dot*kappa + vA*kappa_dot;
  annotation (
    Icon(coordinateSystem(extent={{-100,-100},{100,100}}), graphics={
      Rectangle(extent={{-100,100},{100,-100}}, lineColor={0,0,127}, fillColor={255,255,255},
        fillPattern=FillPattern.Solid),
      Line(points={{-80,-60},{-50,-60},{-30,40},{40,40},{60,-60},{80,-60}}, color={0,0,127}),
      Text(extent={{-150,150},{150,110}}, textString="%name", textColor={0,0,255})}),
    Documentation(info="<html>
<p>The commanded motion of the paper's Section 3, as in <code>maggibot.numerics.manoeuvre.Manoeuvre</code>:
speed and path curvature follow quintic smooth steps, so vA, beta_dot and their first and
second derivatives are continuous. beta_dot = vA*kappa. The default values give the paper's
manoeuvre (0.3 m/s, a 90 degree left turn of radius 2 m, 21.47 s in all).</p>
</html>"));
end ManoeuvreProfile;
