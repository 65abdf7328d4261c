//! The paper's published figures, as printed (Nandakumar, Halikias, Zolotas, section IV): the
//! independent reference the tests and `qft paper` hold our results against. What DESIGN.md
//! marks as inconsistent is kept as printed too; the comparison says where it does not hold.

/// Table 2 of the paper: |Bu| and |Bl| (dB) at the design frequencies.
pub const TABLE2: [(f64, f64); 10] = [
    (0.0000, 0.0000),
    (0.0003, -0.0004),
    (0.0013, -0.0018),
    (0.0300, -0.0437),
    (0.1030, -0.1733),
    (-1.0882, -3.8959),
    (-6.1353, -14.0514),
    (-30.1052, -55.7940),
    (-35.8489, -65.5845),
    (-41.9907, -76.4891),
];

/// Table 3: closed-loop max and min gain (dB) over 3^5 plants, no prefilter.
pub const TABLE3: [(f64, f64); 10] = [
    (0.0000, 0.0000),
    (0.0008, 0.0002),
    (0.0032, 0.0007),
    (0.0777, 0.0177),
    (0.2796, 0.0631),
    (2.2479, 0.5656),
    (2.7065, 1.3864),
    (-4.7396, -17.7778),
    (-8.3369, -21.1456),
    (-7.1198, -23.9876),
];

/// Table 4 as printed: ("Target gain", "Achieved gain") in dB.
pub const TABLE4: [(f64, f64); 10] = [
    (0.0000, 0.0000),
    (-0.0005, -0.0006),
    (-0.0021, -0.0022),
    (-0.0528, -0.0546),
    (-0.2120, -0.2065),
    (-4.8403, -3.8989),
    (-12.2030, -12.1397),
    (-31.8440, -31.6909),
    (-36.7536, -35.9755),
    (-43.9554, -43.6862),
];

/// The paper's PDD2 gains.
pub const PAPER_K: [f64; 3] = [0.004, 0.002, 4.9778e-5];
