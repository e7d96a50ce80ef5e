within;
// TEST STAND-IN: a minimal subset of the Modelica Standard Library 4.0.0, written for the
// maggibot test suite only (tests/test_modelica.py). It is NOT the MSL and is not shipped.
// It declares exactly the classes MaggiRobot uses, with the MSL's names and equations.
package Modelica "TEST STAND-IN for the Modelica Standard Library (subset used by MaggiRobot)"
  package Icons "Icons (empty stand-ins)"
    partial package Package "Icon for packages" end Package;
    partial package BasesPackage "Icon for packages of base classes" end BasesPackage;
    partial package SourcesPackage "Icon for packages of sources" end SourcesPackage;
    partial package ExamplesPackage "Icon for packages of examples" end ExamplesPackage;
    partial package UtilitiesPackage "Icon for utility packages" end UtilitiesPackage;
    partial model Example "Icon for runnable examples" end Example;
  end Icons;

  package Constants "Constants"
    final constant Real pi = 2*asin(1.0) "pi";
  end Constants;

  package Units "SI units"
    package SI "SI types"
      type Time = Real(final quantity="Time", final unit="s");
      type Length = Real(final quantity="Length", final unit="m");
      type Velocity = Real(final quantity="Velocity", final unit="m/s");
      type Mass = Real(final quantity="Mass", final unit="kg", min=0);
      type MomentOfInertia = Real(final quantity="MomentOfInertia", final unit="kg.m2");
      type Force = Real(final quantity="Force", final unit="N");
      type Torque = Real(final quantity="Torque", final unit="N.m");
      type Energy = Real(final quantity="Energy", final unit="J");
      type Angle = Real(final quantity="Angle", final unit="rad", displayUnit="deg");
      type AngularVelocity = Real(final quantity="AngularVelocity", final unit="rad/s");
      type AngularAcceleration = Real(final quantity="AngularAcceleration", final unit="rad/s2");
      type Current = Real(final quantity="ElectricCurrent", final unit="A");
      type Resistance = Real(final quantity="Resistance", final unit="Ohm");
      type Inductance = Real(final quantity="Inductance", final unit="H");
      type ElectricalTorqueConstant = Real(final quantity="ElectricalTorqueConstant", final unit="N.m/A");
    end SI;
  end Units;

  package Blocks "Block library"
    package Interfaces "Connectors"
      connector RealInput = input Real "'input Real' as connector";
      connector RealOutput = output Real "'output Real' as connector";
    end Interfaces;
    package Sources "Signal sources"
      block Ramp "Generate ramp signal"
        parameter Real height = 1 "Height of ramps";
        parameter Modelica.Units.SI.Time duration(min=0.0, start=2) "Duration of ramp";
        parameter Real offset = 0 "Offset of output signal y";
        parameter Modelica.Units.SI.Time startTime = 0 "Output y = offset for time < startTime";
        Modelica.Blocks.Interfaces.RealOutput y "Connector of Real output signal";
      equation
        y = offset + (if time < startTime then 0 else if time < (startTime + duration)
          then (time - startTime)*height/duration else height);
      end Ramp;
    end Sources;
  end Blocks;

  package Mechanics "Mechanics"
    package Rotational "1-dimensional rotational mechanics"
      package Interfaces "Connectors"
        connector Flange_a "One-dimensional rotational flange of a shaft (filled circle icon)"
          Modelica.Units.SI.Angle phi "Absolute rotation angle of flange";
          flow Modelica.Units.SI.Torque tau "Cut torque in the flange";
        end Flange_a;
        connector Flange_b "One-dimensional rotational flange of a shaft (non-filled circle icon)"
          Modelica.Units.SI.Angle phi "Absolute rotation angle of flange";
          flow Modelica.Units.SI.Torque tau "Cut torque in the flange";
        end Flange_b;
      end Interfaces;
      package Components "Components"
        model Inertia "1D-rotational component with inertia"
          Modelica.Mechanics.Rotational.Interfaces.Flange_a flange_a "Left flange of shaft";
          Modelica.Mechanics.Rotational.Interfaces.Flange_b flange_b "Right flange of shaft";
          parameter Modelica.Units.SI.MomentOfInertia J(min=0, start=1) "Moment of inertia";
          parameter StateSelect stateSelect = StateSelect.default "Priority to use phi and w as states";
          Modelica.Units.SI.Angle phi(stateSelect=stateSelect) "Absolute rotation angle of component";
          Modelica.Units.SI.AngularVelocity w(stateSelect=stateSelect) "Absolute angular velocity";
          Modelica.Units.SI.AngularAcceleration a "Absolute angular acceleration";
        equation
          phi = flange_a.phi;
          phi = flange_b.phi;
          w = der(phi);
          a = der(w);
          J*a = flange_a.tau + flange_b.tau;
        end Inertia;
        model IdealGear "Ideal gear without inertia (support fixed: useSupport = false)"
          parameter Real ratio(start=1) "Transmission ratio (flange_a.phi/flange_b.phi)";
          Modelica.Mechanics.Rotational.Interfaces.Flange_a flange_a "Flange of left shaft";
          Modelica.Mechanics.Rotational.Interfaces.Flange_b flange_b "Flange of right shaft";
        equation
          flange_a.phi = ratio*flange_b.phi;
          0 = ratio*flange_a.tau + flange_b.tau;
        end IdealGear;
      end Components;
    end Rotational;
  end Mechanics;
  annotation (version="4.0.0");
end Modelica;
