//! Elevation grids for importers whose data has no heights (OpenStreetMap): an ESRI ASCII grid
//! (`.asc`) in WGS84 longitude/latitude degrees, heights in metres.
//!
//! ```text
//! ncols        4
//! nrows        3
//! xllcorner    24.93        (or xllcenter: longitude of the lower-left cell's centre)
//! yllcorner    60.16        (or yllcenter)
//! cellsize     0.0005       (degrees; or dx / dy)
//! NODATA_value -9999        (optional)
//! 12.0 12.5 13.1 14.0       (nrows rows of ncols values, the northernmost row first)
//! …
//! ```
//!
//! Heights are sampled bilinearly between cell centres and clamped to the grid's edge outside
//! it. NODATA cells take the lowest valid height. The vertical datum is the grid's: the OSM
//! importer records it as the scene's (see `OsmOptions::dem`).

use crate::bake::BakeError;
use std::path::Path;

/// Most cells a grid may have (64 M: 256 MiB of heights).
pub const MAX_CELLS: usize = 1 << 26;

/// An elevation grid in longitude/latitude degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct Dem {
    /// Columns (west → east) and rows.
    pub cols: usize,
    /// Rows (south → north, as stored here).
    pub rows: usize,
    /// Longitude and latitude of the south-west cell's centre, degrees.
    pub origin: (f64, f64),
    /// Cell size in longitude and latitude, degrees.
    pub cell: (f64, f64),
    /// Heights, metres, row-major from the southern row.
    pub heights: Vec<f32>,
}

fn bad(path: &str, msg: impl std::fmt::Display) -> BakeError {
    BakeError::Malformed(format!("elevation grid {path}: {msg}"))
}

impl Dem {
    /// Reads an ESRI ASCII grid file.
    pub fn load(path: &Path) -> Result<Dem, BakeError> {
        let text = std::fs::read_to_string(path).map_err(|e| BakeError::Io {
            op: "reading",
            path: path.to_path_buf(),
            source: e,
        })?;
        Dem::parse(&text, &path.display().to_string())
    }

    /// Parses an ESRI ASCII grid; `name` is used in errors.
    pub fn parse(text: &str, name: &str) -> Result<Dem, BakeError> {
        let mut words = text.split_ascii_whitespace().peekable();
        let (mut cols, mut rows) = (None, None);
        let (mut x, mut y, mut centre) = (None, None, false);
        let (mut dx, mut dy, mut nodata) = (None, None, None);
        while let Some(w) = words.peek() {
            if w.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '+' || c == '.') {
                break;
            }
            let key = words.next().expect("peeked").to_ascii_lowercase();
            let v: f64 = words
                .next()
                .ok_or_else(|| bad(name, format!("{key} has no value")))?
                .parse()
                .map_err(|e| bad(name, format!("{key}: {e}")))?;
            if !v.is_finite() {
                return Err(bad(name, format!("{key} is not finite")));
            }
            match key.as_str() {
                "ncols" => cols = Some(v),
                "nrows" => rows = Some(v),
                "xllcorner" => x = Some(v),
                "yllcorner" => y = Some(v),
                "xllcenter" => {
                    x = Some(v);
                    centre = true;
                }
                "yllcenter" => {
                    y = Some(v);
                    centre = true;
                }
                "cellsize" => {
                    dx = Some(v);
                    dy = Some(v);
                }
                "dx" => dx = Some(v),
                "dy" => dy = Some(v),
                "nodata_value" => nodata = Some(v),
                _ => return Err(bad(name, format!("unknown header key {key:?}"))),
            }
        }
        let need = |v: Option<f64>, k: &str| v.ok_or_else(|| bad(name, format!("no {k}")));
        let count = |v: f64, k: &str| -> Result<usize, BakeError> {
            if v.fract() == 0.0 && (2.0..=65536.0).contains(&v) {
                Ok(v as usize)
            } else {
                Err(bad(
                    name,
                    format!("{k} {v} is not a whole number in 2..=65536"),
                ))
            }
        };
        let cols = count(need(cols, "ncols")?, "ncols")?;
        let rows = count(need(rows, "nrows")?, "nrows")?;
        if cols * rows > MAX_CELLS {
            return Err(bad(
                name,
                format!("{cols} × {rows} cells, at most {MAX_CELLS}"),
            ));
        }
        let (dx, dy) = (need(dx, "cellsize")?, need(dy, "cellsize")?);
        if !(dx > 0.0 && dy > 0.0 && dx <= 1.0 && dy <= 1.0) {
            return Err(bad(name, "cell size must be in (0, 1] degrees"));
        }
        let (mut x, mut y) = (need(x, "xllcorner")?, need(y, "yllcorner")?);
        if !centre {
            x += dx * 0.5;
            y += dy * 0.5;
        }
        let east = x + dx * (cols - 1) as f64;
        let north = y + dy * (rows - 1) as f64;
        if !((-180.0..=180.0).contains(&x)
            && east <= 180.0
            && (-90.0..=90.0).contains(&y)
            && north <= 90.0)
        {
            return Err(bad(
                name,
                "the grid is not within longitudes −180..180 and latitudes −90..90 (it must be in WGS84 degrees)",
            ));
        }
        let mut file_rows: Vec<f32> = Vec::with_capacity(cols * rows);
        for w in words {
            if file_rows.len() == cols * rows {
                return Err(bad(name, format!("more than {cols} × {rows} values")));
            }
            let v: f64 = w
                .parse()
                .map_err(|e| bad(name, format!("value {w:?}: {e}")))?;
            file_rows.push(if Some(v) == nodata || !v.is_finite() {
                f32::NAN
            } else if v.abs() < 20_000.0 {
                v as f32
            } else {
                return Err(bad(name, format!("height {v} m is not within ±20 km")));
            });
        }
        if file_rows.len() != cols * rows {
            return Err(bad(
                name,
                format!(
                    "{} values, the header says {cols} × {rows}",
                    file_rows.len()
                ),
            ));
        }
        let lowest = file_rows
            .iter()
            .copied()
            .filter(|v| !v.is_nan())
            .fold(f32::INFINITY, f32::min);
        if !lowest.is_finite() {
            return Err(bad(name, "every cell is NODATA"));
        }
        // The file lists the northern row first.
        let mut heights = Vec::with_capacity(cols * rows);
        for r in (0..rows).rev() {
            heights.extend(
                file_rows[r * cols..(r + 1) * cols]
                    .iter()
                    .map(|v| if v.is_nan() { lowest } else { *v }),
            );
        }
        Ok(Dem {
            cols,
            rows,
            origin: (x, y),
            cell: (dx, dy),
            heights,
        })
    }

    /// Height at a longitude/latitude (degrees), metres: bilinear between cell centres,
    /// clamped to the grid outside it.
    pub fn height(&self, lon: f64, lat: f64) -> f32 {
        let fx = ((lon - self.origin.0) / self.cell.0).clamp(0.0, (self.cols - 1) as f64);
        let fy = ((lat - self.origin.1) / self.cell.1).clamp(0.0, (self.rows - 1) as f64);
        let (i, j) = (
            (fx as usize).min(self.cols - 2),
            (fy as usize).min(self.rows - 2),
        );
        let (tx, ty) = ((fx - i as f64) as f32, (fy - j as f64) as f32);
        let at = |a: usize, b: usize| self.heights[b * self.cols + a];
        let south = at(i, j) * (1.0 - tx) + at(i + 1, j) * tx;
        let north = at(i, j + 1) * (1.0 - tx) + at(i + 1, j + 1) * tx;
        south * (1.0 - ty) + north * ty
    }

    /// `true` if the point lies within the grid's cell centres.
    pub fn covers(&self, lon: f64, lat: f64) -> bool {
        let fx = (lon - self.origin.0) / self.cell.0;
        let fy = (lat - self.origin.1) / self.cell.1;
        (0.0..=(self.cols - 1) as f64).contains(&fx) && (0.0..=(self.rows - 1) as f64).contains(&fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GRID: &str = "ncols 3\nnrows 2\nxllcorner 10.0\nyllcorner 50.0\ncellsize 0.5\nNODATA_value -9999\n\
                        4 5 -9999\n1 2 3\n";

    #[test]
    fn a_grid_reads_north_row_first_and_interpolates_between_centres() {
        let d = Dem::parse(GRID, "t").unwrap();
        assert_eq!((d.cols, d.rows), (3, 2));
        // Centre of the south-west cell.
        assert_eq!(d.origin, (10.25, 50.25));
        assert_eq!(d.height(10.25, 50.25), 1.0);
        assert_eq!(d.height(10.25, 50.75), 4.0);
        // NODATA takes the lowest height.
        assert_eq!(d.height(11.25, 50.75), 1.0);
        assert!((d.height(10.5, 50.5) - 3.0).abs() < 1e-6);
        // Clamped outside.
        assert_eq!(d.height(0.0, 0.0), 1.0);
        assert!(d.covers(10.5, 50.5) && !d.covers(9.0, 50.5));
    }

    #[test]
    fn malformed_grids_are_errors_that_say_what_is_wrong() {
        let e = |t: &str| Dem::parse(t, "t").unwrap_err().to_string();
        assert!(
            e("ncols 3\nnrows 2\nxllcorner 10\nyllcorner 50\ncellsize 0.5\n1 2 3\n")
                .contains("3 values")
        );
        assert!(e("ncols 3.5\nnrows 2\n").contains("ncols"));
        assert!(
            e("ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 0.001\n")
                .contains("65536")
        );
        assert!(
            e("ncols 3\nnrows 2\nxllcorner 500000\nyllcorner 50\ncellsize 0.5\n1 2 3 4 5 6\n")
                .contains("WGS84")
        );
        assert!(e("ncols 2\nnrows 2\nfoo 1\n").contains("foo"));
        assert!(
            e("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 0.1\n1 2 3 x\n")
                .contains("\"x\"")
        );
        assert!(e("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 0.1\nNODATA_value 0\n0 0 0 0\n").contains("NODATA"));
    }
}
