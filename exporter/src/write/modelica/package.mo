within;
package HydraulicQft "QFT force control of a hydraulic actuator: plants, controller, reference and closed loops"

  connector RealInput = input Real "Real input signal (plug-compatible with Modelica.Blocks.Interfaces.RealInput)";
  connector RealOutput = output Real "Real output signal (plug-compatible with Modelica.Blocks.Interfaces.RealOutput)";

  function regRoot "Signed square root r(dp), blended below dpLam into an odd cubic (C1 at |dp| = dpLam)"
    input Real dp "pressure drop";
    input Real dpLam "laminar blend width";
    output Real y "sign(dp) sqrt(|dp|) for |dp| >= dpLam";
  protected
    Real q;
  algorithm
    if abs(dp) >= dpLam then
      y := sign(dp) * sqrt(abs(dp));
    else
      q := dp / dpLam;
      y := sqrt(dpLam) * q * (1.25 - 0.25 * q * q);
    end if;
  end regRoot;

  block ForceStep "Reference force: offset plus a step of height height at startTime"
    parameter Real height(unit = "N") = 1000 "height of the step";
    parameter Real offset(unit = "N") = 0 "constant part";
    parameter Real startTime(unit = "s") = 0 "time of the step";
    RealOutput r(unit = "N") "reference force";
  equation
    r = offset + (if time < startTime then 0 else height);
    annotation(Documentation(info = "<html><p>r(t) = offset + height H(t - startTime), H the unit step
(1 from startTime on), as the step part of ForceReference.fmu.</p></html>"));
  end ForceStep;

  block TransferFunction "Transfer function b(s)/a(s) as a state-space block (controllable canonical form)"
    parameter Real b[:] = {1} "numerator coefficients, descending powers of s";
    parameter Real a[:] = {1, 1} "denominator coefficients, descending powers of s";
    RealInput u "input";
    RealOutput y "output";
  protected
    parameter Integer na = size(a, 1);
    parameter Integer nb = size(b, 1);
    parameter Integer nx = na - 1;
    parameter Real bb[na] = cat(1, zeros(na - nb), b);
    Real x[nx](each start = 0, each fixed = true) "x[nx] = u/a(s), x[i] its (nx - i)th derivative";
  equation
    der(x[1]) = (u - a[2:na] * x) / a[1];
    for i in 2:nx loop
      der(x[i]) = x[i - 1];
    end for;
    y = (bb[2:na] - bb[1] / a[1] * a[2:na]) * x + bb[1] / a[1] * u;
    annotation(Documentation(info = "<html><p>y = b(s)/a(s) u, proper (size(b) &lt;= size(a)), starting at rest.
States x with der(x[1]) = (u - a[2:] x)/a[1], der(x[i]) = x[i-1]; y = (b[2:] - b[1] a[2:]/a[1]) x + b[1]/a[1] u,
b padded with leading zeros. Written with explicit equations, so it needs no library.</p></html>"));
  end TransferFunction;

  block QftController "QFT compensator u = sat(K(s) (F(s) r - y)) with anti-windup"
    parameter Real K_num[:] = @K_NUM@ "controller K numerator, descending powers of s";
    parameter Real K_den[:] = @K_DEN@ "controller K denominator, descending powers of s";
    parameter Real F_num[:] = @F_NUM@ "prefilter F numerator, descending powers of s";
    parameter Real F_den[:] = @F_DEN@ "prefilter F denominator, descending powers of s";
    parameter Real u_min(unit = "V") = -10 "lower output limit";
    parameter Real u_max(unit = "V") = 10 "upper output limit";
    RealInput r(unit = "N") "force reference";
    RealInput y(unit = "N") "measured force";
    RealOutput u(unit = "V") "valve voltage";
    Real rf(unit = "N") "prefiltered reference F(s) r";
    Real e(unit = "N") "error rf - y";
    Real v(unit = "V") "controller output before saturation";
    Real windup(unit = "V/s") "rate of v from K's states that the anti-windup removes (0 when unsaturated)";
  protected
    parameter Integer nf = size(F_den, 1) - 1;
    parameter Integer nk = size(K_den, 1) - 1;
    parameter Real fb[nf + 1] = cat(1, zeros(nf + 1 - size(F_num, 1)), F_num);
    parameter Real kb[nk + 1] = cat(1, zeros(nk + 1 - size(K_num, 1)), K_num);
    parameter Real fc[nf] = fb[2:nf + 1] - fb[1] / F_den[1] * F_den[2:nf + 1] "prefilter output row";
    parameter Real kc[nk] = kb[2:nk + 1] - kb[1] / K_den[1] * K_den[2:nk + 1] "controller output row";
    parameter Real fd = fb[1] / F_den[1] "prefilter feedthrough";
    parameter Real kd = kb[1] / K_den[1] "controller feedthrough";
    Real xf[nf](each start = 0, each fixed = true) "prefilter states";
    Real xk[nk](each start = 0, each fixed = true) "controller states";
    Real dxf[nf] "prefilter state derivatives";
    Real dxk[nk] "controller state derivatives when not held";
    Real dvk(unit = "V/s") "rate of v that K's states give, with the inputs held";
  equation
    dxf[1] = (r - F_den[2:nf + 1] * xf) / F_den[1];
    for i in 2:nf loop
      dxf[i] = xf[i - 1];
    end for;
    der(xf) = dxf;
    rf = fc * xf + fd * r;
    e = rf - y;
    dxk[1] = (e - K_den[2:nk + 1] * xk) / K_den[1];
    for i in 2:nk loop
      dxk[i] = xk[i - 1];
    end for;
    v = kc * xk + kd * e;
    dvk = kc * dxk;
    windup = noEvent(if v > u_max then max(dvk, 0) else if v < u_min then min(dvk, 0) else 0);
    der(xk) = dxk - windup / (kc * kc) * kc;
    u = min(max(v, u_min), u_max);
    annotation(Documentation(info = "<html><p>Prefilter F(s) = F_num/F_den on the reference r, controller
K(s) = K_num/K_den on the error F r - y, output u = clamp(K (F r - y), u_min, u_max). Both are state-space
realisations (controllable canonical form) written as explicit equations; the default coefficients are the exported
design's.</p><p>Anti-windup, the continuous-time form of QftController.fmu's conditional integration: while v is
beyond a limit, the part of K's state rate that would drive v further out (dvk, the rate of v that K's states give
with r and y held) is projected away (windup), so K does not wind up; the prefilter keeps running. The FMU instead
holds K's states for a whole communication step when that step's change of v points outwards; holding the states
outright in continuous time makes the hold switch on and off endlessly (a sliding mode) at the limit, which the
projection avoids. The two agree while u is inside its limits and differ in detail while it is saturated.</p><p>u depends directly on r and y (a biproper K).</p></html>"));
  end QftController;

  model ActuatorLinear "Linearised hydraulic force actuator G(s), voltage V to force deviation F"
@LINEAR_PARAMS@
    RealInput V(unit = "V") "valve voltage";
    RealOutput F(unit = "N") "contact force (deviation from the operating point)";
    Real xsp(unit = "m", start = 0, fixed = true) "spool position";
    Real x(unit = "m", start = 0, fixed = true) "piston position";
    Real v(unit = "m/s", start = 0, fixed = true) "piston velocity";
    Real dPi(unit = "Pa", start = 0, fixed = true) "chamber i pressure deviation";
    Real dPo(unit = "Pa", start = 0, fixed = true) "chamber o pressure deviation";
  equation
    tau * der(xsp) = ksp * V - xsp;
    C * der(dPi) = Ks * xsp - Kp * dPi - Ai * v;
    C * der(dPo) = -Ks * xsp - Kp * dPo + Ao * v;
    der(x) = v;
    ma * der(v) = Ai * dPi - Ao * dPo - d * v - ke * x;
    F = ke * x;
    annotation(Documentation(info = "<html><p>The linearised equations of the paper, whose transfer function is
exactly</p><pre>G(s) = F/V = ksp/(tau s + 1) Ks ke (Ai + Ao) / ((Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s)</pre>
<p>(the load force f = Ai dPi - Ao dPo obeys C f' = Ks (Ai + Ao) xsp - Kp f - (Ai^2 + Ao^2) v). Parameters are
Table 1's, in SI units; defaults are the exported plant's nominal values. As ActuatorLinear.fmu.</p></html>"));
  end ActuatorLinear;

  model ActuatorNonlinear "Nonlinear hydraulic force actuator, output F as deviation from the operating point"
@LINEAR_PARAMS@
@EXTRA_PARAMS@
    final parameter Real w(unit = "m") = Ks / (Cd * sqrt((Ps - Pr) / rho)) "orifice area gradient";
    final parameter Real kv = Cd * w * sqrt(2 / rho) "orifice coefficient";
    final parameter Real kl(unit = "m3/(Pa.s)") = Kp / 2 "leakage conductance of each path";
    final parameter Real V0(unit = "m3") = C * beta "chamber volume at the operating point";
    final parameter Real Pm(unit = "Pa") = (Ps + Pr) / 2 "chamber pressure at the operating point";
    final parameter Real F0(unit = "N") = (Ai - Ao) * Pm "contact force at the operating point";
    final parameter Real x0(unit = "m") = F0 / ke "piston position at the operating point";
    RealInput V(unit = "V") "valve voltage";
    RealOutput F(unit = "N") "contact force minus the operating-point preload F0";
    Real F_contact(unit = "N") "total contact force ke x";
    Real xsp(unit = "m", start = 0, fixed = true) "spool position";
    Real x(unit = "m", start = x0, fixed = true) "piston position from the contact point";
    Real v(unit = "m/s", start = 0, fixed = true) "piston velocity";
    Real Pi(unit = "Pa", start = Pm, fixed = true) "blind-side chamber pressure, absolute";
    Real Po(unit = "Pa", start = Pm, fixed = true) "rod-side chamber pressure, absolute";
    Real xe(unit = "m") "spool opening beyond the dead band";
    Real pic(unit = "Pa") "Pi within [p_min, p_max]";
    Real poc(unit = "Pa") "Po within [p_min, p_max]";
    Real qi(unit = "m3/s") "flow into chamber i";
    Real qo(unit = "m3/s") "flow out of chamber o";
    Real Vi(unit = "m3") "chamber i volume";
    Real Vo(unit = "m3") "chamber o volume";
    Real rate_i(unit = "Pa/s") "rate of Pi before the pressure limits";
    Real rate_o(unit = "Pa/s") "rate of Po before the pressure limits";
  equation
    der(xsp) = (ksp * min(max(V, -V_max), V_max) - xsp) / tau;
    xe = if xsp > xdb then xsp - xdb else if xsp < -xdb then xsp + xdb else 0;
    pic = min(max(Pi, p_min), p_max);
    poc = min(max(Po, p_min), p_max);
    qi = (if xe >= 0 then kv * xe * regRoot(Ps - pic, dp_lam) else kv * xe * regRoot(pic - Pr, dp_lam))
      + kl * ((Ps - pic) - (pic - Pr));
    qo = (if xe >= 0 then kv * xe * regRoot(poc - Pr, dp_lam) else kv * xe * regRoot(Ps - poc, dp_lam))
      + kl * ((poc - Pr) - (Ps - poc));
    Vi = max(V0 + Ai * (x - x0), 0.01 * V0);
    Vo = max(V0 - Ao * (x - x0), 0.01 * V0);
    rate_i = beta / Vi * (qi - Ai * v);
    rate_o = beta / Vo * (Ao * v - qo);
    der(Pi) = if (Pi <= p_min and rate_i < 0) or (Pi >= p_max and rate_i > 0) then 0 else rate_i;
    der(Po) = if (Po <= p_min and rate_o < 0) or (Po >= p_max and rate_o > 0) then 0 else rate_o;
    der(x) = v;
    ma * der(v) = Ai * pic - Ao * poc - d * v - ke * x;
    F_contact = ke * x;
    F = F_contact - F0;
    annotation(Documentation(info = "<html><p>The equations of ActuatorNonlinear.fmu (models/src/nonlinear.rs):</p><pre>
valve lag       tau xsp' = ksp sat(V) - xsp            sat: clamp to [-V_max, V_max]
dead band       xe = xsp - xdb sign(xsp) if |xsp| &gt; xdb, else 0
orifices        xe &gt;= 0: qi_v = kv xe r(Ps - Pi), qo_v = kv xe r(Po - Pr)
                xe &lt;  0: qi_v = kv xe r(Pi - Pr), qo_v = kv xe r(Ps - Po)     kv = Cd w sqrt(2/rho)
leakage         qi = qi_v + kl (Ps - Pi) - kl (Pi - Pr),  qo = qo_v + kl (Po - Pr) - kl (Ps - Po)
chambers        Vi = V0 + Ai (x - x0),  Vo = V0 - Ao (x - x0)  (each at least 1% of V0)
                Pi' = beta/Vi (qi - Ai v),  Po' = beta/Vo (Ao v - qo)
mechanics       ma v' = Ai Pi - Ao Po - d v - ke x,  x' = v
output          F = ke x - F0
</pre><p>r is the signed square root blended into a cubic below dp_lam (regRoot). Pressures are used clamped to
[p_min, p_max] and their rates are zeroed where they would push further out (the FMU also clamps the state after
each integrator step; the piston leaving the modelled stroke is an error there, here only the volume floor acts).
w = Ks/(Cd sqrt((Ps - Pr)/rho)), kl = Kp/2 and V0 = C beta make the linearisation at the operating point (valve at
null, Pi = Po = Pm = (Ps + Pr)/2, x0 = F0/ke, F0 = (Ai - Ao) Pm) exactly G(s). The model starts there.</p></html>"));
  end ActuatorNonlinear;

  package Examples "Closed loops of the exported design"

    model ClosedLoop "1000 N reference step through the QFT compensator and the linearised actuator"
      HydraulicQft.ForceStep reference(height = 1000);
      HydraulicQft.QftController controller;
      HydraulicQft.ActuatorLinear plant;
    equation
      connect(reference.r, controller.r);
      connect(controller.u, plant.V);
      connect(plant.F, controller.y);
      annotation(experiment(StartTime = 0, StopTime = 3, Interval = 0.001, Tolerance = 1e-8),
        Documentation(info = "<html><p>reference.r -&gt; controller.r, controller.u -&gt; plant.V,
plant.F -&gt; controller.y: the loop of ClosedLoop.ssp as one Modelica model. plant.F follows F(s)T(s) 1000 N,
the trace of <code>qft step --json</code>.</p></html>"));
    end ClosedLoop;

    model ClosedLoopNonlinear "1000 N reference step through the QFT compensator and the nonlinear actuator"
      HydraulicQft.ForceStep reference(height = 1000);
      HydraulicQft.QftController controller;
      HydraulicQft.ActuatorNonlinear plant;
    equation
      connect(reference.r, controller.r);
      connect(controller.u, plant.V);
      connect(plant.F, controller.y);
      annotation(experiment(StartTime = 0, StopTime = 3, Interval = 0.001, Tolerance = 1e-8),
        Documentation(info = "<html><p>The loop of ClosedLoopNonlinear.ssp as one Modelica model: plant.F is
the force deviation from the operating point; compare with <code>qft step --nonlinear --json</code>.</p></html>"));
    end ClosedLoopNonlinear;
  end Examples;

  annotation(version = "@VERSION@", Documentation(info = "<html><p>Exported by hydraulic-qft @VERSION@
(<code>qft export modelica</code>) for the design and plant it was given. Self-contained: no Modelica Standard
Library is needed; the connectors RealInput and RealOutput are short classes of input Real and output Real, so they
connect to MSL blocks.</p><ul><li>ActuatorLinear, ActuatorNonlinear: the plants (V [V] in, F [N] out)</li>
<li>QftController: prefilter and controller with saturation and anti-windup (r, y [N] in, u [V] out)</li>
<li>ForceStep: the reference; TransferFunction: a generic b(s)/a(s) block</li>
<li>Examples.ClosedLoop, Examples.ClosedLoopNonlinear: the closed loops, 3 s</li></ul></html>"));
end HydraulicQft;
