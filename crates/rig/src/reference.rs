//! The monolithic reference: the rig of DESIGN §1 from the same component
//! libraries, with no FMI boundary. All parts step together with a small
//! internal step δ (default 10 µs, far below the 0.2 ms communication step),
//! exchanging their port values every δ; the controller samples at its own
//! sample_time with the position and velocity of that instant. With δ this
//! small the exchange lag (which the tubes compensate) has converged: halving
//! δ changes the piston position by a few micrometres at most, a tenth of
//! the 0.1 mm the co-simulation must keep to (tested: under 10 µm).

use controller::{Controller, ControllerParams, Mode};
use cylinder::{Cylinder, CylinderParams, Port};
use tube::{End, Tube, TubeParams};
use valve::{PortFlow, Spool, Valve, ValveParams};

use crate::variants::Variant;

/// The rig's parameters: each component's, as the FMUs' defaults give them.
#[derive(Debug, Clone)]
pub struct RigParams {
    pub valve: ValveParams,
    pub tube: TubeParams,
    pub cylinder: CylinderParams,
    pub controller: ControllerParams,
}

impl RigParams {
    /// A variant as its SSD has it: the components' defaults with the
    /// variant's bound values, and the given controller.
    pub fn new(variant: Variant, mode: Mode, kp: f64, frequency: f64) -> Self {
        let bindings = variant.bindings().into_iter().map(|(c, v, x)| (format!("{c}.{v}"), x)).collect::<Vec<_>>();
        Self::bound(&bindings, mode, kp, frequency).expect("a variant binds what the reference models")
    }

    /// The rig of a built system file: the components' defaults with the
    /// values its SSD binds (read, not fitted again), and the given controller.
    pub fn from_system(path: &std::path::Path, mode: Mode, kp: f64, frequency: f64) -> Result<Self, String> {
        let what = path.display().to_string();
        let unpacked = master::archive::unpack(path, &master::archive::Budget::new()).map_err(|e| e.to_string())?;
        let xml = std::fs::read_to_string(unpacked.path().join("SystemStructure.ssd")).map_err(|e| format!("{what}: {e}"))?;
        let spec = master::spec::SystemSpec::from_ssd(&xml, unpacked.path(), &what).map_err(|e| e.to_string())?;
        let mut bindings = Vec::new();
        for c in &spec.components {
            for p in &c.parameters {
                let value = p
                    .text
                    .trim()
                    .parse::<f64>()
                    .map_err(|_| format!("{what}: {}.{} = {} is not a number", c.name, p.name, p.text))?;
                bindings.push((format!("{}.{}", c.name, p.name), value));
            }
        }
        Self::bound(&bindings, mode, kp, frequency)
    }

    /// The defaults with `component.variable` values applied; one the
    /// reference does not model is an error.
    fn bound(bindings: &[(String, f64)], mode: Mode, kp: f64, frequency: f64) -> Result<Self, String> {
        let mut tube = TubeParams::DEFAULT;
        let cylinder = CylinderParams::DEFAULT;
        let (mut omega_p, mut zeta_p, mut lengths) =
            (ControllerParams::DEFAULT.omega_p, ControllerParams::DEFAULT.zeta_p, [None; 2]);
        for (name, value) in bindings {
            match name.as_str() {
                "tube_a.length" => lengths[0] = Some(*value),
                "tube_b.length" => lengths[1] = Some(*value),
                "controller.omega_p" => omega_p = *value,
                "controller.zeta_p" => zeta_p = *value,
                other => return Err(format!("the monolithic reference does not model a binding of {other}")),
            }
        }
        if lengths[0] != lengths[1] {
            return Err(format!("the monolithic reference needs equal tubes, not {lengths:?}"));
        }
        if let Some(length) = lengths[0] {
            tube.length = length;
        }
        Ok(RigParams {
            valve: ValveParams::DEFAULT,
            tube,
            cylinder,
            controller: ControllerParams {
                mode,
                kp,
                omega_p,
                zeta_p,
                omega_d: 3.0 * omega_p,
                ref_frequency: frequency,
                ..ControllerParams::DEFAULT
            },
        })
    }
}

/// One sample of the reference run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    pub t: f64,
    pub x: f64,
    pub x_ref: f64,
    pub p_a: f64,
    pub p_b: f64,
}

pub struct Rig {
    valve: Valve,
    spools: [Spool; 2],
    ports: [PortFlow; 2],
    tubes: [Tube; 2],
    cylinder: Cylinder,
    controller: Controller,
    t: f64,
}

impl Rig {
    /// At rest at the cylinder's balanced start, valves at i_center.
    pub fn new(p: &RigParams) -> Self {
        let cylinder = Cylinder::new(p.cylinder, 0.0);
        let tubes = [Tube::new(p.tube, cylinder.p_a), Tube::new(p.tube, cylinder.p_b)];
        let valve = Valve::new(p.valve.clone());
        let spool = p.valve.spool();
        let controller = Controller::new(p.controller, 0.0, cylinder.x, 0.0, 0.0);
        let spools = [Spool::at_rest(&spool, controller.last.i_ext), Spool::at_rest(&spool, controller.last.i_ret)];
        let zc = p.tube.zc();
        let ports = [valve.connect(spools[0].x, tubes[0].waves()[0], zc), valve.connect(spools[1].x, tubes[1].waves()[0], zc)];
        Rig { valve, spools, ports, tubes, cylinder, controller, t: 0.0 }
    }

    pub fn state(&self) -> State {
        State { t: self.t, x: self.cylinder.x, x_ref: self.controller.last.x_ref, p_a: self.cylinder.p_a, p_b: self.cylinder.p_b }
    }

    /// Advances by δ: every part with the others' values of this instant.
    pub fn step(&mut self, delta: f64) {
        let zc = self.tubes[0].zc();
        let t = self.t;
        // The controller samples at its instants with the current motion.
        self.controller.step(t, delta, self.cylinder.x, self.cylinder.v, 0.0);
        let currents = [self.controller.last.i_ext, self.controller.last.i_ret];
        let waves = [self.tubes[0].waves(), self.tubes[1].waves()];
        let chamber = [self.cylinder.p_a, self.cylinder.p_b];
        let flows = self.cylinder.port_flows();
        let spool = self.valve.params.spool();
        for k in 0..2 {
            let valve_end = End { p: self.ports[k].p, mdot: self.ports[k].mdot };
            self.tubes[k].step(t, delta, valve_end, End { p: chamber[k], mdot: flows[k] });
        }
        self.cylinder.step(delta, Port { c: waves[0][1], zc }, Port { c: waves[1][1], zc }, 0.0);
        for k in 0..2 {
            self.spools[k].step(&spool, currents[k], delta);
            self.ports[k] = self.valve.connect(self.spools[k].x, waves[k][0], zc);
        }
        self.t = t + delta;
    }

    /// Runs to `stop`, calling `sample` every `every` steps (and at the start).
    pub fn run(&mut self, stop: f64, delta: f64, every: usize, mut sample: impl FnMut(State)) {
        sample(self.state());
        let steps = (stop / delta).round() as usize;
        for k in 1..=steps {
            self.step(delta);
            if k % every == 0 {
                sample(self.state());
            }
        }
    }
}

/// The reference run: positions at every `interval` up to `stop`.
pub fn reference(p: &RigParams, stop: f64, delta: f64, interval: f64) -> Vec<State> {
    let mut rig = Rig::new(p);
    let mut out = Vec::new();
    let every = (interval / delta).round().max(1.0) as usize;
    rig.run(stop, delta, every, |s| out.push(s));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_has_converged_in_its_step() {
        for variant in Variant::ALL {
            let length = variant.tube_length();
            let p = RigParams::new(variant, Mode::PZ, 7.5, 1.0);
            let coarse = reference(&p, 1.5, 1e-5, 1e-3);
            let fine = reference(&p, 1.5, 5e-6, 1e-3);
            let worst = coarse.iter().zip(&fine).map(|(a, b)| (a.x - b.x).abs()).fold(0.0, f64::max);
            println!("L = {length} m: halving δ from 10 to 5 µs moves the piston by at most {:.3} µm", worst * 1e6);
            assert!(worst < 1e-5, "{worst}");
            let tracking = coarse.iter().filter(|s| s.t > 1.0).map(|s| (s.x_ref - s.x).abs()).fold(0.0, f64::max);
            assert!(tracking < 0.01, "the reference rig tracks: {tracking}");
        }
    }
}
