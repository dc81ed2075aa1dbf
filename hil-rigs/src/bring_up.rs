//! Bringing a rig up from the command line: the rig file with the command's overrides,
//! whether a side of it can be brought up on this machine, and what `rig check` says of it.

use std::path::Path;

use crate::layout::Layout;
use crate::rig::{Implementation, Rig, RigError, Side};

impl Rig {
    /// The rig `name` (shipped name or file) with the command line's zenoh endpoint and bus
    /// `<rig>` overrides, validated again with them, its files (and `certs` instead of its
    /// own certificate directory) checked for `side`.
    pub fn with_overrides(
        name: &str,
        endpoint: Option<&str>,
        bus_rig: Option<&str>,
        certs: Option<&Path>,
        side: Side,
    ) -> Result<Rig, RigError> {
        let mut rig = Rig::resolve(name)?;
        if let (Some(ep), Some(z)) = (endpoint, rig.spec.zenoh.as_mut()) {
            z.endpoint = ep.to_string();
        }
        if let Some(b) = bus_rig {
            rig.spec.bus_rig = Some(b.to_string());
        }
        let file = rig.file.display().to_string();
        rig.spec.validate(&file)?;
        rig.check_files(certs, Some(side))?;
        Ok(rig)
    }
}

impl Layout {
    /// Refuses to bring up `side` where it has nothing to do: a Pi side that runs no
    /// service, or any side but the PC of an in-process rig.
    pub fn check_side(&self, side: Side) -> Result<(), RigError> {
        let invalid = |expected: &str| RigError::Invalid {
            file: self.rig.file.display().to_string(),
            key: "services".into(),
            value: format!("side {}", side.name()),
            expected: expected.into(),
        };
        if side == Side::Pi && self.processes_of(side).next().is_none() {
            return Err(invalid("a service of the rig on the pi (none runs there)"));
        }
        if self.in_process() && side != Side::Pc {
            return Err(invalid("the pc: an in-process rig runs on the pc only"));
        }
        Ok(())
    }

    /// What `rig check` says of `side`: its processes, a process with several services (or
    /// the one of an in-process rig) as `[name: a, b]`, a real service marked `(real)`;
    /// `None` when nothing runs there.
    pub fn side_summary(&self, side: Side) -> Option<String> {
        let procs: Vec<String> = self
            .processes_of(side)
            .map(|p| {
                let names: Vec<String> = p
                    .services
                    .iter()
                    .map(|s| match s.implementation {
                        Implementation::Real => format!("{} (real)", s.kind),
                        Implementation::Emulated => s.kind.to_string(),
                    })
                    .collect();
                if p.services.len() > 1 || self.in_process() {
                    format!("[{}: {}]", p.name, names.join(", "))
                } else {
                    names.join(", ")
                }
            })
            .collect();
        (!procs.is_empty()).then(|| format!("{}: {}", side.name(), procs.join(", ")))
    }

    /// The line `rig check` ends with: services, processes, transport, clock, failsafe.
    pub fn summary(&self) -> String {
        let spec = &self.rig.spec;
        format!(
            "rig '{}' ok: {} services in {} processes over {}, clock {:?}, failsafe {} ms",
            spec.name,
            spec.services.len(),
            self.processes.len(),
            self.rig.transport().name(),
            spec.clock,
            spec.failsafe.command_timeout_ms
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_says_which_process_holds_what_on_each_side() {
        let one = Layout::resolve("emulated").expect("shipped");
        let pc = one.side_summary(Side::Pc).expect("the pc runs the bench");
        assert!(pc.starts_with("pc: [") && pc.contains("physics"), "{pc}");
        assert_eq!(one.side_summary(Side::Pi), None);
        assert!(
            one.summary().starts_with("rig 'emulated' ok: "),
            "{}",
            one.summary()
        );
        assert!(one.check_side(Side::Pc).is_ok());
        let e = one.check_side(Side::Pi).expect_err("nothing on the pi");
        assert!(e.to_string().contains("side pi"), "{e}");

        let per = Layout::resolve("local-processes-per-service").expect("shipped");
        let pc = per.side_summary(Side::Pc).expect("processes");
        // One service per process: no brackets.
        assert!(!pc.contains('[') && pc.contains("rudder"), "{pc}");
    }

    #[test]
    fn overrides_are_checked_again_with_the_file() {
        let rig = Rig::with_overrides("emulated", None, Some("lab-7"), None, Side::Pc)
            .expect("a valid override");
        assert_eq!(rig.spec.bus_rig.as_deref(), Some("lab-7"));
        let e =
            Rig::with_overrides("no-such-rig", None, None, None, Side::Pc).expect_err("unknown");
        assert!(e.to_string().contains("no-such-rig"), "{e}");
    }
}
