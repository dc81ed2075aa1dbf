//! Every shipped parameter file (`services/*/params/*.toml`) gives each value a unit, a source
//! and a plausible range, and each value not marked `tuned` lies inside its range: a fit
//! that pushes a value outside fails here.

use std::path::Path;

use sailbench_params::provenance::{check, SourceKind};

#[test]
fn every_shipped_value_has_a_source_and_a_plausible_value() {
    let services = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("services/");
    let mut files = 0;
    let mut fitted = 0;
    for service in std::fs::read_dir(services).expect("services/") {
        let dir = service.expect("entry").path().join("params");
        let Ok(list) = std::fs::read_dir(&dir) else {
            continue;
        };
        for f in list {
            let path = f.expect("entry").path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            let text = std::fs::read_to_string(&path).expect("read");
            let entries =
                check(&text, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"));
            assert!(!entries.is_empty(), "{}: no values", path.display());
            fitted += entries
                .iter()
                .filter(|e| e.annotation.kind == SourceKind::Fitted)
                .inspect(|e| {
                    assert!(
                        e.annotation.detail.contains("sailbench calibrate"),
                        "{} {}: a fitted value names the command that fitted it: {}",
                        path.display(),
                        e.key,
                        e.annotation.detail
                    );
                })
                .count();
            files += 1;
        }
    }
    assert!(files >= 6, "found {files} parameter files");
    assert!(fitted >= 2, "the two calibrated powers are marked fitted");
}
