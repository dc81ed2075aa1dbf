//! Sail chooser on a small synthetic map with a known optimum, and bad map files.

use sailbench_control::{ForceMap, MapError, SailChooser, SailError, Tack};

/// F over phi 0..350 step 10 for thetas 0, 30, 60 (right tack): a ridge peaking at 180, 170 and
/// 200, heights 1, 2, 3, plus a 10 N spike at Phi = 0, which is never reachable for these
/// thetas and must be skipped. The left tack is the mirror image (Phi -> 360 - Phi).
fn f_right(theta: f64, phi: f64) -> f64 {
    if phi == 0.0 {
        return 10.0;
    }
    let (a, peak) = match theta as u32 {
        0 => (1.0, 180.0),
        30 => (2.0, 170.0),
        60 => (3.0, 200.0),
        _ => unreachable!(),
    };
    a - (phi - peak).abs() / 100.0
}

fn synthetic_csv() -> String {
    let mut s = String::from(
        "# synthetic map for tests\n# second comment\ntack,theta_deg,phi_deg,f_forward_n\n",
    );
    for tack in ["left", "right"] {
        for theta in [60.0, 0.0, 30.0] {
            for k in 0..36 {
                let phi = f64::from(k) * 10.0;
                let f = if tack == "right" {
                    f_right(theta, phi)
                } else {
                    f_right(theta, (360.0 - phi) % 360.0)
                };
                s.push_str(&format!("{tack},{theta},{phi},{f}\n"));
            }
        }
    }
    s
}

fn chooser() -> SailChooser {
    SailChooser::new(ForceMap::from_csv_str(&synthetic_csv(), "synthetic.csv").unwrap())
}

#[test]
fn picks_the_known_optimum_between_rows() {
    let c = chooser();
    // theta 40: 2/3 of the 30 row + 1/3 of the 60 row; piecewise linear in Phi with its
    // maximum at 170: F = 2/3 * 2 + 1/3 * (3 - 0.3).
    let r = c.choose(Tack::Right, 40.0).unwrap();
    assert_eq!(r.phi_deg, 170.0);
    assert!((r.f_forward_n - (4.0 / 3.0 + 0.9)).abs() < 1e-12, "{r:?}");
    // sail = -wrap180(170 - 40 - 180) = 50: boom out to starboard with the wind on port.
    assert!((r.sail_angle_deg - 50.0).abs() < 1e-12);
    assert_eq!(r.theta_s_deg, 40.0);
    // theta 55: 1/6 and 5/6: maximum at 200, sail = -wrap180(200 - 55 - 180) = 35.
    let r = c.choose(Tack::Right, 55.0).unwrap();
    assert_eq!(r.phi_deg, 200.0);
    assert!((r.sail_angle_deg - 35.0).abs() < 1e-12);
    // On a row exactly.
    let r = c.choose(Tack::Right, 60.0).unwrap();
    assert_eq!((r.phi_deg, r.f_forward_n), (200.0, 3.0));
}

#[test]
fn left_tack_mirrors_the_right() {
    let c = chooser();
    let r = c.choose(Tack::Left, 40.0).unwrap();
    assert_eq!(r.phi_deg, 190.0);
    assert_eq!(r.theta_s_deg, -40.0);
    assert!(
        (r.sail_angle_deg + 50.0).abs() < 1e-12,
        "boom to port: {r:?}"
    );
    let by_heading = c.choose_for_heading(-40.0).unwrap();
    assert_eq!(by_heading, r);
    assert_eq!(c.choose_for_heading(40.0).unwrap().tack, Tack::Right);
}

#[test]
fn unreachable_spike_is_skipped() {
    let c = chooser();
    for theta in [0.0, 15.0, 30.0, 45.0, 60.0] {
        for tack in [Tack::Right, Tack::Left] {
            let r = c.choose(tack, theta).unwrap();
            assert_ne!(r.phi_deg, 0.0, "{tack} {theta}");
            assert!(r.f_forward_n < 10.0);
            assert!(r.sail_angle_deg.abs() <= 90.0);
        }
    }
}

#[test]
fn theta_outside_the_map_is_an_error() {
    let e = chooser().choose(Tack::Right, 70.0).unwrap_err();
    assert_eq!(
        e,
        SailError::ThetaOutOfRange {
            tack: Tack::Right,
            theta_deg: 70.0,
            min: 0.0,
            max: 60.0
        }
    );
    assert!(e
        .to_string()
        .contains("outside the map's theta range [0, 60]"));
    assert!(chooser().choose(Tack::Right, f64::NAN).is_err());
}

#[test]
fn no_reachable_cell_is_an_error() {
    let csv = "tack,theta_deg,phi_deg,f_forward_n\nright,30,0,1\nleft,30,0,1\n";
    let c = SailChooser::new(ForceMap::from_csv_str(csv, "x.csv").unwrap());
    assert_eq!(
        c.choose(Tack::Right, 30.0),
        Err(SailError::NoReachableCell {
            tack: Tack::Right,
            theta_deg: 30.0
        })
    );
}

fn bad(csv: &str) -> String {
    ForceMap::from_csv_str(csv, "maps/bad.csv")
        .unwrap_err()
        .to_string()
}

const H: &str = "tack,theta_deg,phi_deg,f_forward_n\n";

#[test]
fn bad_maps_are_rejected_with_clear_messages() {
    let cases: Vec<(String, &str)> = vec![
        (
            "# c\nright,0,0,1\n".into(),
            "maps/bad.csv:2: header `right,0,0,1`: expected `tack,theta_deg,phi_deg,f_forward_n`",
        ),
        (
            "# only a comment\n".into(),
            "maps/bad.csv:2: header `<end of file>`: expected",
        ),
        (
            format!("{H}right,0,0,1\nup,0,0,1\n"),
            "maps/bad.csv:3: column 1 (tack): value `up`: expected `right` or `left`",
        ),
        (
            format!("{H}right,200,0,1\n"),
            "maps/bad.csv:2: column 2 (theta_deg): value `200`: expected a finite number in [0, 180]",
        ),
        (
            format!("{H}right,0,360,1\n"),
            "maps/bad.csv:2: column 3 (phi_deg): value `360`: expected a finite number in [0, 360)",
        ),
        (
            format!("{H}right,0,0,nan\n"),
            "maps/bad.csv:2: column 4 (f_forward_n): value `nan`: expected a finite number",
        ),
        (
            format!("{H}right,0,abc,1\n"),
            "column 3 (phi_deg): value `abc`",
        ),
        (
            format!("{H}right,0,0\n"),
            "maps/bad.csv:2: 3 fields in `right,0,0`: expected 4",
        ),
        (
            format!("{H}right,0,0,1\nleft,0,0,1\nright,0.0,0,2\n"),
            "maps/bad.csv:4: duplicate cell tack=right theta_deg=0 phi_deg=0: expected each cell once (first at line 2)",
        ),
        (
            format!("{H}right,0,0,1\nright,0,10,1\nright,5,0,1\nleft,0,0,1\n"),
            "maps/bad.csv: tack right: no row for theta_deg=5 phi_deg=10: expected a full rectangular grid (2 theta x 2 phi values)",
        ),
        (
            format!("{H}right,0,0,1\n"),
            "maps/bad.csv: no rows for tack `left`",
        ),
    ];
    for (csv, want) in cases {
        let got = bad(&csv);
        assert!(got.contains(want), "for\n{csv}\ngot:  {got}\nwant: {want}");
    }
}

#[test]
fn load_reads_a_file_and_names_a_missing_one() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("sail_chooser_load");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("map.csv");
    std::fs::write(&path, synthetic_csv()).unwrap();
    let c = SailChooser::load(&path).unwrap();
    assert_eq!(c.map().source(), path.as_path());
    assert_eq!(c.choose(Tack::Right, 40.0).unwrap().phi_deg, 170.0);

    let missing = dir.join("absent.csv");
    let e = SailChooser::load(&missing).unwrap_err();
    assert!(matches!(e, MapError::Io { .. }));
    assert!(e.to_string().contains("absent.csv: cannot read"), "{e}");
}
