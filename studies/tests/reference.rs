//! The paper's table shipped in scenarios/reference is the project's reference table.

use crate::common;
use sailbench_studies::report::Reference;

#[test]
fn the_shipped_paper_table_equals_the_project_reference() {
    let dir = &common::root().join("scenarios");
    let shipped = Reference::load(&dir.join("reference/paper-table1.toml")).expect("shipped table");
    assert_eq!(shipped.heading_angle_deg, [35.0, 40.0, 45.0, 50.0, 55.0]);
    let project = dir.join("../../shared/reference/paper-table1.toml");
    if !project.is_file() {
        eprintln!(
            "no {} here: only the shipped table is checked",
            project.display()
        );
        return;
    }
    let reference = Reference::load(&project).expect("project table");
    assert_eq!(shipped.heading_angle_deg, reference.heading_angle_deg);
    assert_eq!(
        shipped.total_energy_5_loops_j,
        reference.total_energy_5_loops_j
    );
    assert_eq!(shipped.energy_per_loop_j, reference.energy_per_loop_j);
    assert_eq!(shipped.tacking_energy_j, reference.tacking_energy_j);
    let text = |p: &std::path::Path| {
        std::fs::read_to_string(p)
            .expect("read")
            .lines()
            .filter(|l| !l.starts_with("source"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        text(&dir.join("reference/paper-table1.toml")),
        text(&project),
        "the copies differ"
    );
}
