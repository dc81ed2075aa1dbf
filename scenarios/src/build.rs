//! Which build of the program runs: part of every campaign's fingerprint, so that a campaign
//! directory is never resumed by another build (its model code may differ).

use std::sync::OnceLock;

/// The program's version and the GNU build id of the running executable (a hash of its
/// linked contents, written by the linker): `0.1.0+0cdd8ff1…`. Without a readable build
/// id, the version and `+unknown-build`.
pub fn id() -> &'static str {
    static ID: OnceLock<String> = OnceLock::new();
    ID.get_or_init(|| {
        let build = gnu_build_id().unwrap_or_else(|| "unknown-build".into());
        format!("{}+{build}", env!("CARGO_PKG_VERSION"))
    })
}

/// The build id note of `/proc/self/exe`, as hex. The file is read through a cache that
/// fetches only the headers and the note (the executable is hundreds of MB with its debug
/// information); `object` bounds every length it reads by the file's size.
fn gnu_build_id() -> Option<String> {
    use object::read::elf::ElfFile64;
    use object::read::{Object, ReadCache};
    let exe = std::fs::File::open("/proc/self/exe").ok()?;
    let cache = ReadCache::new(exe);
    let elf = ElfFile64::<object::Endianness, _>::parse(&cache).ok()?;
    let id = elf.build_id().ok()??;
    Some(id.iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_build_id_is_this_executables() {
        let id = super::id();
        assert!(id.starts_with(env!("CARGO_PKG_VERSION")), "{id}");
        // The toolchain links with a build id; binutils' `readelf -n` shows the same hex.
        let out = std::process::Command::new("readelf")
            .arg("-n")
            .arg(std::env::current_exe().expect("this test's executable"))
            .output()
            .expect("readelf (binutils, beside gcc)");
        let text = String::from_utf8_lossy(&out.stdout);
        let want = text
            .lines()
            .find_map(|l| l.trim().strip_prefix("Build ID: "))
            .expect("readelf shows a build id");
        assert_eq!(id, format!("{}+{want}", env!("CARGO_PKG_VERSION")));
    }
}
