//! The forward-force map (paper Fig. 4): F_forward over (theta, Phi) for each tack, loaded from
//! the CSV format of the top-level `CONVENTIONS.md` (section "Forward-force map CSV") and
//! checked to be a full rectangular grid per tack.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{read_then, MapError};
use sailbench_geometry::Tack;

/// The required header line.
pub const HEADER: &str = "tack,theta_deg,phi_deg,f_forward_n";

/// The rules of a value, one place for the CSV and for [`MapBits`]: a theta, a Phi, a force.
fn theta_ok(v: f64) -> bool {
    v.is_finite() && (0.0..=180.0).contains(&v)
}
const THETA_EXPECTED: &str = "a finite number in [0, 180]";
fn phi_ok(v: f64) -> bool {
    v.is_finite() && (0.0..360.0).contains(&v)
}
const PHI_EXPECTED: &str = "a finite number in [0, 360)";
const FORCE_EXPECTED: &str = "a finite number (newtons)";

/// One tack's grid: `f[i][j]` is F_forward at `thetas[i]`, `phis[j]`, both ascending.
#[derive(Debug, Clone, PartialEq)]
pub struct TackGrid {
    /// Distinct theta values, ascending, degrees in [0, 180].
    pub thetas: Vec<f64>,
    /// Distinct Phi values, ascending, degrees in [0, 360).
    pub phis: Vec<f64>,
    /// Forward force, newtons, `f[theta index][phi index]`.
    pub f: Vec<Vec<f64>>,
}

/// A validated forward-force map holding both tacks.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceMap {
    right: TackGrid,
    left: TackGrid,
    source: PathBuf,
}

impl ForceMap {
    /// Reads and validates a map file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, MapError> {
        let io = |file, source| MapError::Io { file, source };
        read_then(path.as_ref(), io, Self::from_csv_str)
    }

    /// Parses and validates CSV text; `file` labels error messages.
    ///
    /// Lines that are empty or start with `#` are skipped anywhere; fields are trimmed; the first
    /// other line must be [`HEADER`]. Both tacks must be present, each as a full grid.
    pub fn from_csv_str(text: &str, file: impl AsRef<Path>) -> Result<Self, MapError> {
        let file = file.as_ref();
        let mut header_seen = false;
        // (tack, theta bits, phi bits) -> (value, line)
        // Sized for the text's lines at once, not grown by rehashing.
        let lines = text.bytes().filter(|b| *b == b'\n').count() + 1;
        let mut cells: HashMap<(Tack, u64, u64), (f64, usize)> = HashMap::with_capacity(lines);
        for (line, l) in sailbench_params::content_lines(text) {
            if !header_seen {
                let normalized: Vec<&str> = l.split(',').map(str::trim).collect();
                if normalized.join(",") != HEADER {
                    return Err(MapError::Header {
                        file: file.to_path_buf(),
                        line,
                        found: l.to_owned(),
                        expected: HEADER,
                    });
                }
                header_seen = true;
                continue;
            }
            let (tack, theta, phi, f) = parse_row(file, line, l)?;
            let key = (tack, canon(theta).to_bits(), canon(phi).to_bits());
            if let Some(&(_, first_line)) = cells.get(&key) {
                return Err(MapError::Duplicate {
                    file: file.to_path_buf(),
                    line,
                    first_line,
                    tack,
                    theta,
                    phi,
                });
            }
            cells.insert(key, (f, line));
        }
        if !header_seen {
            return Err(MapError::Header {
                file: file.to_path_buf(),
                line: text.lines().count() + 1,
                found: "<end of file>".to_owned(),
                expected: HEADER,
            });
        }
        let right = build_grid(file, Tack::Right, &cells)?;
        let left = build_grid(file, Tack::Left, &cells)?;
        Ok(Self {
            right,
            left,
            source: file.to_path_buf(),
        })
    }

    /// The grid of one tack.
    pub fn grid(&self, tack: Tack) -> &TackGrid {
        match tack {
            Tack::Right => &self.right,
            Tack::Left => &self.left,
        }
    }

    /// The file (or label) the map was loaded from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// The map as CSV in the format [`Self::from_csv_str`] reads; every value is written
    /// in Rust's shortest round-trip form, so reading it back gives the same map bit for
    /// bit (how a run's setup travels to the processes of a rig).
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(64 * 1024);
        out.push_str(HEADER);
        out.push('\n');
        for tack in [Tack::Right, Tack::Left] {
            let g = self.grid(tack);
            for (i, theta) in g.thetas.iter().enumerate() {
                for (j, phi) in g.phis.iter().enumerate() {
                    let f =
                        g.f.get(i)
                            .and_then(|row| row.get(j))
                            .copied()
                            .unwrap_or(f64::NAN);
                    // Into the string itself: a `format!` per row was an allocation
                    // each for the 26 000 rows of the shipped map.
                    let _ = writeln!(out, "{},{theta:?},{phi:?},{f:?}", tack.as_str());
                }
            }
        }
        out
    }
}

/// One tack's grid as the IEEE-754 bits of its values ([`MapBits`]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct GridBits {
    /// Theta values, ascending.
    pub thetas: Vec<u64>,
    /// Phi values, ascending.
    pub phis: Vec<u64>,
    /// Forward force, theta-major: the value at `thetas[i]`, `phis[j]` is at
    /// `i * phis.len() + j`.
    pub f: Vec<u64>,
}

/// A map as the bits of its values: how a run's setup carries it to the processes of a rig
/// (`RunFile`). It comes back bit for bit, as the CSV of [`ForceMap::to_csv`] does, but
/// without printing and parsing 78 000 numbers and hashing 26 000 cells: that was 7 ms
/// of each process's start-up, and each process of a run starts with it (BENCHMARKS.md).
/// Read back through [`ForceMap::from_bits`], by the rules the CSV is read by.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MapBits {
    /// The right tack's grid.
    pub right: GridBits,
    /// The left tack's grid.
    pub left: GridBits,
}

impl ForceMap {
    /// The map as the bits of its values.
    pub fn to_bits(&self) -> MapBits {
        let grid = |g: &TackGrid| GridBits {
            thetas: g.thetas.iter().map(|v| v.to_bits()).collect(),
            phis: g.phis.iter().map(|v| v.to_bits()).collect(),
            f: g.f.iter().flatten().map(|v| v.to_bits()).collect(),
        };
        MapBits {
            right: grid(&self.right),
            left: grid(&self.left),
        }
    }

    /// A map from the bits of its values, checked by the rules of the CSV: both tacks
    /// present, angles finite, in range and strictly ascending, a full grid of finite
    /// forces; `file` labels error messages.
    pub fn from_bits(bits: &MapBits, file: impl AsRef<Path>) -> Result<Self, MapError> {
        let file = file.as_ref();
        Ok(Self {
            right: grid_from_bits(file, Tack::Right, &bits.right)?,
            left: grid_from_bits(file, Tack::Left, &bits.left)?,
            source: file.to_path_buf(),
        })
    }
}

/// One tack's grid from its bits (see [`ForceMap::from_bits`]).
fn grid_from_bits(file: &Path, tack: Tack, g: &GridBits) -> Result<TackGrid, MapError> {
    let bad = |what: String, expected: &'static str| MapError::Grid {
        file: file.to_path_buf(),
        tack,
        what,
        expected,
    };
    if g.thetas.is_empty() {
        return Err(MapError::MissingTack {
            file: file.to_path_buf(),
            tack,
        });
    }
    let axis = |bits: &[u64], name: &str, ok: fn(f64) -> bool, expected: &'static str| {
        let mut out = Vec::with_capacity(bits.len());
        for (i, &b) in bits.iter().enumerate() {
            let v = canon(f64::from_bits(b));
            if !ok(v) {
                return Err(bad(format!("{name}[{i}] = {v}"), expected));
            }
            if out.last().is_some_and(|&prev: &f64| prev >= v) {
                return Err(bad(
                    format!("{name}[{i}] = {v} after {}", out[i - 1]),
                    "strictly ascending values",
                ));
            }
            out.push(v);
        }
        Ok(out)
    };
    let thetas = axis(&g.thetas, "theta_deg", theta_ok, THETA_EXPECTED)?;
    let phis = axis(&g.phis, "phi_deg", phi_ok, PHI_EXPECTED)?;
    if phis.is_empty() || Some(g.f.len()) != thetas.len().checked_mul(phis.len()) {
        return Err(bad(
            format!(
                "{} forces for {} theta x {} phi values",
                g.f.len(),
                thetas.len(),
                phis.len()
            ),
            "one force per (theta, phi) cell",
        ));
    }
    let mut f = Vec::with_capacity(thetas.len());
    for (i, row) in g.f.chunks(phis.len()).enumerate() {
        let row: Vec<f64> = row.iter().map(|&b| f64::from_bits(b)).collect();
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err(bad(
                format!(
                    "f_forward_n at theta_deg={} phi_deg={} = {}",
                    thetas[i], phis[j], row[j]
                ),
                FORCE_EXPECTED,
            ));
        }
        f.push(row);
    }
    Ok(TackGrid { thetas, phis, f })
}

/// Normalizes -0.0 to 0.0 so bit patterns compare like values.
fn canon(v: f64) -> f64 {
    if v == 0.0 {
        0.0
    } else {
        v
    }
}

type Row = (Tack, f64, f64, f64);

fn parse_row(file: &Path, line: usize, l: &str) -> Result<Row, MapError> {
    // Four fields into an array, not a vector: one allocation less per row.
    let mut fields = [""; 4];
    let mut found = 0;
    for (slot, field) in l.split(',').enumerate() {
        if let Some(f) = fields.get_mut(slot) {
            *f = field.trim();
        }
        found += 1;
    }
    if found != 4 {
        return Err(MapError::FieldCount {
            file: file.to_path_buf(),
            line,
            found,
            text: l.to_owned(),
        });
    }
    let err = |column: usize, name: &'static str, expected: &'static str| MapError::Field {
        file: file.to_path_buf(),
        line,
        column,
        name,
        value: fields[column - 1].to_owned(),
        expected,
    };
    let tack = match fields[0] {
        "right" => Tack::Right,
        "left" => Tack::Left,
        _ => return Err(err(1, "tack", "`right` or `left`")),
    };
    let num = |column: usize| {
        fields[column - 1]
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
    };
    let theta = num(2)
        .filter(|&v| theta_ok(v))
        .ok_or_else(|| err(2, "theta_deg", THETA_EXPECTED))?;
    let phi = num(3)
        .filter(|&v| phi_ok(v))
        .ok_or_else(|| err(3, "phi_deg", PHI_EXPECTED))?;
    let f = num(4).ok_or_else(|| err(4, "f_forward_n", FORCE_EXPECTED))?;
    Ok((tack, theta, phi, f))
}

fn build_grid(
    file: &Path,
    tack: Tack,
    cells: &HashMap<(Tack, u64, u64), (f64, usize)>,
) -> Result<TackGrid, MapError> {
    let mut thetas: Vec<f64> = Vec::new();
    let mut phis: Vec<f64> = Vec::new();
    for &(t, th, ph) in cells.keys() {
        if t == tack {
            thetas.push(f64::from_bits(th));
            phis.push(f64::from_bits(ph));
        }
    }
    if thetas.is_empty() {
        return Err(MapError::MissingTack {
            file: file.to_path_buf(),
            tack,
        });
    }
    for v in [&mut thetas, &mut phis] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let mut f = Vec::with_capacity(thetas.len());
    for &th in &thetas {
        let mut row = Vec::with_capacity(phis.len());
        for &ph in &phis {
            match cells.get(&(tack, th.to_bits(), ph.to_bits())) {
                Some(&(v, _)) => row.push(v),
                None => {
                    return Err(MapError::MissingCell {
                        file: file.to_path_buf(),
                        tack,
                        theta: th,
                        phi: ph,
                        n_theta: thetas.len(),
                        n_phi: phis.len(),
                    })
                }
            }
        }
        f.push(row);
    }
    Ok(TackGrid { thetas, phis, f })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "# synthetic\ntack,theta_deg,phi_deg,f_forward_n\n\
        right,0,0,1\nright,0,90,2\nright,10,0,3\nright,10,90,4\n\
        left,5,180,-1\n";

    #[test]
    fn parses_grid_sorted() {
        let m = ForceMap::from_csv_str(SMALL, "small.csv").unwrap();
        let g = m.grid(Tack::Right);
        assert_eq!(g.thetas, vec![0.0, 10.0]);
        assert_eq!(g.phis, vec![0.0, 90.0]);
        assert_eq!(g.f, vec![vec![1.0, 2.0], vec![3.0, 4.0]]);
        assert_eq!(m.grid(Tack::Left).f, vec![vec![-1.0]]);
    }

    #[test]
    fn rows_in_any_order_and_crlf() {
        let t = "tack,theta_deg,phi_deg,f_forward_n\r\nright,10,90,4\r\nleft,5,180,-1\r\n\
            right,0,0,1\r\nright,10,0,3\r\nright,0,90,2\r\n";
        let a = ForceMap::from_csv_str(t, "x").unwrap();
        let b = ForceMap::from_csv_str(SMALL, "x").unwrap();
        assert_eq!(a.grid(Tack::Right), b.grid(Tack::Right));
    }

    #[test]
    fn bits_give_back_the_map_of_the_csv_bit_for_bit() {
        let text = "tack,theta_deg,phi_deg,f_forward_n\nright,0,0,0.1\nright,0,90,-0.0\n\
            right,10.000000000000002,0,3e-300\nright,10.000000000000002,90,4\nleft,5,180,-1\n";
        let m = ForceMap::from_csv_str(text, "m.csv").unwrap();
        let back = ForceMap::from_bits(&m.to_bits(), "m.csv").unwrap();
        assert_eq!(back, m);
        for tack in [Tack::Right, Tack::Left] {
            let (a, b) = (m.grid(tack), back.grid(tack));
            let bits = |g: &TackGrid| -> Vec<u64> {
                g.f.iter()
                    .flatten()
                    .chain(&g.thetas)
                    .map(|v| v.to_bits())
                    .collect()
            };
            assert_eq!(bits(a), bits(b), "{tack}");
        }
        assert_eq!(
            ForceMap::from_csv_str(&back.to_csv(), "m.csv").unwrap(),
            m,
            "and the CSV of the map read back from bits"
        );
    }

    /// What `from_bits` says of the small map's bits after `damage`.
    fn damaged(damage: impl Fn(&mut MapBits)) -> String {
        let mut bits = ForceMap::from_csv_str(SMALL, "s").unwrap().to_bits();
        damage(&mut bits);
        match ForceMap::from_bits(&bits, "run.json") {
            Ok(_) => "read".into(),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn damaged_bits_are_a_clear_error() {
        assert_eq!(damaged(|_| {}), "read");
        let e = damaged(|b| {
            b.right.f.pop();
        });
        assert!(
            e.contains("run.json: tack right: 3 forces for 2 theta x 2 phi"),
            "{e}"
        );
        let e = damaged(|b| b.right.f.clear());
        assert!(e.contains("0 forces for 2 theta x 2 phi"), "{e}");
        let e = damaged(|b| b.left.phis.clear());
        assert!(e.contains("tack left: 1 forces for 1 theta x 0 phi"), "{e}");
        let e = damaged(|b| b.left.thetas.clear());
        assert!(e.contains("no rows for tack `left`"), "{e}");
        let e = damaged(|b| b.right.thetas.reverse());
        assert!(
            e.contains("theta_deg[1] = 0 after 10: expected strictly ascending"),
            "{e}"
        );
        let e = damaged(|b| b.right.phis[1] = b.right.phis[0]);
        assert!(e.contains("phi_deg[1] = 0 after 0"), "{e}");
        let e = damaged(|b| b.right.phis[1] = 360f64.to_bits());
        assert!(
            e.contains("phi_deg[1] = 360: expected a finite number in [0, 360)"),
            "{e}"
        );
        let e = damaged(|b| b.right.thetas[0] = f64::NAN.to_bits());
        assert!(e.contains("theta_deg[0] = NaN"), "{e}");
        let e = damaged(|b| b.right.f[3] = f64::INFINITY.to_bits());
        assert!(
            e.contains("f_forward_n at theta_deg=10 phi_deg=90 = inf: expected a finite"),
            "{e}"
        );
        // More angles than the forces cover.
        let e = damaged(|b| b.right.thetas.extend([20f64.to_bits(), 30f64.to_bits()]));
        assert!(e.contains("4 forces for 4 theta x 2 phi"), "{e}");
    }
}
