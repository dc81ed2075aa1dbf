//! The emulated paper campaign against the paper's Table I (scenarios/reference): the model
//! never reads that table; this test only compares with it. In sample: the campaign is the
//! one `sailbench calibrate` fitted the two electrical powers to (scenarios/calibration.md);
//! `out_of_sample.rs` checks runs that fit never saw.

use crate::common;

use sailbench_studies::fidelity::{
    self, energies, order_failures, rms_loop, table_best, Residuals,
};

#[test]
fn the_emulated_theta_sweep_reproduces_table_one() {
    let reference = common::reference();
    let (c, results) = common::sail("scenarios/paper-theta-sweep.toml");
    assert!(c.scenario.seeds().len() >= 8, "at least 8 seeds");
    let rows = fidelity::rows(&results, &reference);
    let report = fidelity::text(&rows);
    println!("{report}");
    assert_eq!(rows.len(), reference.heading_angle_deg.len(), "{report}");

    // The paper's headline (Section IV): 40 deg cheapest, 35 dearer than 40, rising from 40.
    let best = table_best(&reference).expect("table");
    assert_eq!(best, 40.0, "the table's own cheapest angle");
    let broken = order_failures(&energies(&rows), best);
    assert!(broken.is_empty(), "{broken:?}\n{report}");

    for r in &rows {
        assert!(
            r.loop_residual().abs() <= 0.05,
            "energy per loop at {} deg off by more than 5 %:\n{report}",
            r.theta_deg
        );
        assert!(
            r.tack_residual().abs() <= 0.10,
            "tacking energy at {} deg off by more than 10 %:\n{report}",
            r.theta_deg
        );
        common::assert_sails_like_the_paper(r, &report);
    }
    let rms = rms_loop(&rows);
    assert!(
        rms <= 0.03,
        "rms {rms} of energy per loop above 3 %:\n{report}"
    );
    assert!(
        rows.windows(2).all(|w| w[1].tack_j > w[0].tack_j),
        "tacking energy must rise with theta (paper Fig. 11(b)):\n{report}"
    );
    assert!(
        rows[0].stall_s > rows[1].stall_s,
        "35 deg must stall more than 40 deg (paper: 35 lies in the no-go zone):\n{report}"
    );
}
