within MaggiRobot;
package Sources "Signal sources: the paper's manoeuvre"
  extends Modelica.Icons.SourcesPackage;
end Sources;
