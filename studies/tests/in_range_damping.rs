//! The variant of the paper campaign on in-range physics (scenarios/in-range-damping.toml):
//! its files keep every value inside its plausible range, tuned ones included, and on it the
//! paper's headline holds in its order (40 deg cheapest, 35 dearer, rising from 40) with the
//! tack counts within one of the paper's. Its energies are not gated: docs/model.md says where
//! they miss (35 deg costs about what 40 does) and why the variant is not the default.

use crate::common;

use common::{root, sail};
use sailbench_params::provenance;
use sailbench_scenarios::Campaign;
use sailbench_studies::fidelity::{self, energies, order_failures};

#[test]
fn every_value_of_the_variant_lies_in_its_plausible_range() {
    let mut boat = Vec::new();
    for f in [
        "scenarios/in-range-damping/physics/boat.toml",
        "scenarios/in-range-damping/physics/pool.toml",
        "scenarios/in-range-damping/controller.toml",
        "scenarios/in-range-damping/electrical.toml",
    ] {
        let text = std::fs::read_to_string(root().join(f)).expect(f);
        let all = provenance::check(&text, f).unwrap_or_else(|e| panic!("{e}"));
        let outside: Vec<_> = all
            .iter()
            .filter(|e| e.number.is_some() && !e.plausible())
            .map(|e| (e.key.clone(), e.number))
            .collect();
        assert!(outside.is_empty(), "{f}: outside their range: {outside:?}");
        if f.ends_with("boat.toml") {
            boat = all;
        }
    }
    // The yaw damping is the hull's, not the tuned 0.02 of the shipped file.
    let value = |k: &str| {
        boat.iter()
            .find(|e| e.key == k)
            .and_then(|e| e.number)
            .unwrap_or_else(|| panic!("{k} missing"))
    };
    let k = value("hull.yaw_lift_n_s2") / value("hull.sway_lift_n_s2_m2");
    assert!(
        (0.0225..=0.053).contains(&k),
        "yaw lift / side lift = {k} m^2, outside strip theory's L^2/12 .. Clarke's 0.053"
    );
    // Its out-of-sample campaigns (docs/model.md's command) sail the variant's boat too.
    let variant = Campaign::load(&root().join("scenarios/in-range-damping.toml")).expect("variant");
    let physics = |c: &Campaign| c.runs.get(0).expect("a run").setup.physics.boat;
    for f in ["holdout-seeds.toml", "fan-band.toml"] {
        let c = Campaign::load(&root().join("scenarios/in-range-damping").join(f))
            .unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(physics(&c), physics(&variant), "{f} sails another boat");
    }
}

#[test]
fn on_in_range_physics_forty_degrees_is_cheapest_in_the_papers_order() {
    let reference = common::reference();
    let (_, results) = sail("scenarios/in-range-damping.toml");
    let rows = fidelity::rows(&results, &reference);
    let report = fidelity::text(&rows);
    println!("{report}");
    assert_eq!(rows.len(), 5, "{report}");
    let broken = order_failures(&energies(&rows), 40.0);
    assert!(broken.is_empty(), "{broken:?}\n{report}");
    for r in &rows {
        common::assert_sails_like_the_paper(r, &report);
    }
}
