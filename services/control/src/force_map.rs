//! The forward-force map (paper Fig. 4): F_forward over (theta, Phi) for each tack, loaded from
//! the CSV format of the top-level `CONVENTIONS.md` (section "Forward-force map CSV") and
//! checked to be a full rectangular grid per tack.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::MapError;
use crate::tack::Tack;

/// The required header line.
pub const HEADER: &str = "tack,theta_deg,phi_deg,f_forward_n";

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
        let path = path.as_ref();
        let text = sailbench_params::read_text(path).map_err(|source| MapError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_csv_str(&text, path)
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
        for (idx, raw) in text.lines().enumerate() {
            let line = idx + 1;
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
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
        .filter(|v| (0.0..=180.0).contains(v))
        .ok_or_else(|| err(2, "theta_deg", "a finite number in [0, 180]"))?;
    let phi = num(3)
        .filter(|v| (0.0..360.0).contains(v))
        .ok_or_else(|| err(3, "phi_deg", "a finite number in [0, 360)"))?;
    let f = num(4).ok_or_else(|| err(4, "f_forward_n", "a finite number (newtons)"))?;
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
}
