within;
package AnodeRegulator
  "Analog high-voltage domain of an ion-implantation accelerator's anode voltage regulator (paper Fig. 1-3, Table 1)"

  connector Pin "Electrical pin"
    Real v(unit = "V") "Potential at the pin";
    flow Real i(unit = "A") "Current flowing into the pin";
  end Pin;

  connector Flange "Rotational flange, speed based: the twist of a compliant shaft is its own state"
    Real w(unit = "rad/s") "Angular velocity of the flange";
    flow Real tau(unit = "N.m") "Torque acting on the component through the flange";
  end Flange;

  model Ground "Electrical ground, zero potential"
    Pin p;
  equation
    p.v = 0;
  end Ground;

  model SignalVoltage "Ideal voltage source set by a signal (the motor driver)"
    Pin p;
    Pin n;
    input Real v(unit = "V") "Voltage between p and n";
  equation
    p.v - n.v = v;
    p.i + n.i = 0;
  end SignalVoltage;

  model Resistor "Armature winding resistance"
    parameter Real R(unit = "Ohm") = 1 "Resistance";
    Pin p;
    Pin n;
  equation
    p.v - n.v = R * p.i;
    p.i + n.i = 0;
  end Resistor;

  model Inductor "Armature winding inductance"
    parameter Real L(unit = "H") = 1 "Inductance";
    Pin p;
    Pin n;
    Real i(start = 0, unit = "A") "Current through the inductor";
  equation
    L * der(i) = p.v - n.v;
    p.i = i;
    p.i + n.i = 0;
  end Inductor;

  model EMF "Electromechanical converter: back EMF e = k_emf w, torque T = k_torque i (Table 1 keeps Ke and Km apart)"
    parameter Real k_emf(unit = "V.s/rad") = 1 "Back-EMF constant";
    parameter Real k_torque(unit = "N.m/A") = 1 "Torque constant";
    Pin p;
    Pin n;
    Flange flange;
  equation
    p.v - n.v = k_emf * flange.w;
    p.i + n.i = 0;
    flange.tau = -k_torque * p.i;
  end EMF;

  model Inertia "Rotating mass between two flanges"
    parameter Real J(unit = "kg.m2") = 1 "Moment of inertia";
    Flange flange_a;
    Flange flange_b;
    Real w(start = 0, unit = "rad/s") "Angular velocity";
  equation
    flange_a.w = w;
    flange_b.w = w;
    J * der(w) = flange_a.tau + flange_b.tau;
  end Inertia;

  model Fixed "Housing at rest"
    Flange flange;
  equation
    flange.w = 0;
  end Fixed;

  model Damper "Viscous friction between two flanges"
    parameter Real d(unit = "N.m.s/rad") = 1 "Damping coefficient";
    Flange flange_a;
    Flange flange_b;
  equation
    flange_b.tau = d * (flange_b.w - flange_a.w);
    flange_a.tau + flange_b.tau = 0;
  end Damper;

  model SpringDamper "Compliant shaft: ks times the integrated relative speed plus Bs times the relative speed"
    parameter Real c(unit = "N.m/rad") = 1 "Stiffness";
    parameter Real d(unit = "N.m.s/rad") = 1 "Damping";
    Flange flange_a;
    Flange flange_b;
    Real phi_rel(start = 0, unit = "rad") "Twist of the shaft";
  equation
    der(phi_rel) = flange_b.w - flange_a.w;
    flange_b.tau = c * phi_rel + d * (flange_b.w - flange_a.w);
    flange_a.tau + flange_b.tau = 0;
  end SpringDamper;

  model TorqueSource "Torque sink: the flange receives tau, so a positive tau brakes what it is connected to"
    Flange flange;
    input Real tau(unit = "N.m") "Braking torque";
  equation
    flange.tau = tau;
  end TorqueSource;

  model VariableTransformer
    "Brush driven by the load shaft; the brush angle scales the grid voltage (linear over the winding)"
    parameter Real phi_full(unit = "rad") = 10 "Brush angle at which the full grid voltage is tapped";
    Flange flange;
    input Real v_grid(unit = "V") "Grid voltage";
    Real phi(start = 0, unit = "rad") "Brush angle";
    output Real v_out(unit = "V") "Tapped voltage";
  equation
    flange.tau = 0;
    der(phi) = flange.w;
    v_out = v_grid * phi / phi_full;
  end VariableTransformer;

  model MotorGenerator "Generates the anode high voltage from the transformer voltage"
    parameter Real k(unit = "1") = 10 "Voltage gain";
    input Real v_in(unit = "V") "Transformer voltage";
    output Real v_hv(unit = "V") "Anode high voltage";
  equation
    v_hv = k * v_in;
  end MotorGenerator;

  model LowPassFilter "First-order low-pass D(s) = k / (T s + 1) on the scaled feedback"
    parameter Real k(unit = "1") = 1 "Gain (scaling of the measured voltage)";
    parameter Real T(unit = "s") = 0.01 "Time constant";
    input Real u "Filter input";
    Real y(start = 0) "Filter output";
  equation
    T * der(y) = k * u - y;
  end LowPassFilter;

  model AnodePlant "DC motor, compliant shaft, brush load, variable transformer, motor generator and feedback filter"
    // Bounds: the physical constants are >= 0 (min = 0, as the Modelica Standard Library declares inertias,
    // dampers and springs); the fault parameters stay in Table 5's range, healthy to the end of the fail band
    // (severity 0 .. FAIL_BAND_END of cosim/faults/fmea.py), rounded outward to two significant digits.
    parameter Real Ra(unit = "Ohm", min = 0.18, max = 3.2) = 0.8 "Armature resistance";
    parameter Real La(unit = "H", min = 0) = 0.01 "Armature inductance";
    parameter Real Ke(unit = "V.s/rad", min = 0) = 1e-4 "Back-EMF constant";
    parameter Real Km(unit = "N.m/A", min = 0) = 1 "Motor torque constant";
    parameter Real Jm(unit = "kg.m2", min = 0) = 0.01 "Rotor moment of inertia";
    parameter Real Bm(unit = "N.m.s/rad", min = 0.1, max = 2.5) = 0.1 "Motor bearing viscous friction";
    parameter Real ks(unit = "N.m/rad", min = 1.3e-3, max = 1) = 1 "Shaft stiffness";
    parameter Real Bs(unit = "N.m.s/rad", min = 2.7e-4, max = 0.2) = 0.2 "Shaft damping";
    parameter Real Jl(unit = "kg.m2", min = 0) = 0.02 "Load moment of inertia";
    parameter Real Bl(unit = "N.m.s/rad", min = 0.4, max = 2.1) = 0.4 "Load viscous friction";
    parameter Real phi_max(unit = "rad", min = 0) = 100 "Brush travel for the full grid voltage";
    parameter Real k_gen(unit = "1", min = 0) = 10.8225 "Motor generator gain: 2.5 kV at 231 V (grid +5 %)";
    parameter Real k_fb(unit = "1", min = 0) = 0.0231725 "Feedback scaling: 5 V at 215.77 V tapped (255 ADC counts)";
    parameter Real T_f(unit = "s", min = 0) = 0.016 "Feedback filter time constant (10 Hz)";

    input Real va(unit = "V") "Armature voltage from the motor driver";
    input Real v_grid(unit = "V") "AC grid voltage (RMS), nominal 220 V";
    input Real Td(unit = "N.m") "Load torque disturbance";
    output Real v_fb(unit = "V") "Filtered, scaled feedback voltage (0..5 V)";
    output Real v_hv(unit = "V") "Anode high voltage";
    output Real w_m(unit = "rad/s") "Rotor angular velocity";
    output Real w_l(unit = "rad/s") "Load angular velocity";
    output Real brush_angle(unit = "rad") "Brush angle of the variable transformer";

    SignalVoltage driver;
    Resistor armatureResistance(R = Ra);
    Inductor armatureInductance(L = La);
    EMF emf(k_emf = Ke, k_torque = Km);
    Ground ground;
    Inertia rotor(J = Jm);
    Damper bearing(d = Bm);
    Fixed housing;
    SpringDamper shaft(c = ks, d = Bs);
    Inertia load(J = Jl);
    Damper loadFriction(d = Bl);
    TorqueSource disturbance;
    VariableTransformer transformer(phi_full = phi_max);
    MotorGenerator generator(k = k_gen);
    LowPassFilter feedback(k = k_fb, T = T_f);
  equation
    driver.v = va;
    connect(driver.p, armatureResistance.p);
    connect(armatureResistance.n, armatureInductance.p);
    connect(armatureInductance.n, emf.p);
    connect(emf.n, driver.n);
    connect(driver.n, ground.p);
    connect(emf.flange, rotor.flange_a);
    connect(rotor.flange_b, bearing.flange_b);
    connect(bearing.flange_a, housing.flange);
    connect(rotor.flange_b, shaft.flange_a);
    connect(shaft.flange_b, load.flange_a);
    connect(load.flange_b, loadFriction.flange_b);
    connect(loadFriction.flange_a, housing.flange);
    connect(load.flange_b, disturbance.flange);
    connect(load.flange_b, transformer.flange);
    disturbance.tau = Td;
    transformer.v_grid = v_grid;
    generator.v_in = transformer.v_out;
    feedback.u = transformer.v_out;
    v_fb = feedback.y;
    v_hv = generator.v_hv;
    w_m = rotor.w;
    w_l = load.w;
    brush_angle = transformer.phi;
  end AnodePlant;
end AnodeRegulator;
