//! The PZ poles `rig tune` found at each variant's operating point. Written
//! by `rig tune --write`; a test tunes again and checks these.

use cylinder::ThermalModel;

/// (variant name, chamber model, ω_p [rad/s], ζ_p).
pub const TUNED: [(&str, ThermalModel, f64, f64); 4] = [
    ("rig", ThermalModel::Energy, 135.7, 0.1472),
    ("rig-long", ThermalModel::Energy, 90.38, 0.1928),
    ("rig", ThermalModel::Polytropic, 134.2, 0.1479),
    ("rig-long", ThermalModel::Polytropic, 93.01, 0.1885),
];
