//! Elevation grids for importers whose data has no heights (OpenStreetMap): a GeoTIFF or an
//! ESRI ASCII grid (`.asc`) in WGS84 longitude/latitude degrees, heights in metres.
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
    /// Reads a GeoTIFF (by its magic bytes) or an ESRI ASCII grid file.
    pub fn load(path: &Path) -> Result<Dem, BakeError> {
        let bytes = std::fs::read(path).map_err(|e| BakeError::Io {
            op: "reading",
            path: path.to_path_buf(),
            source: e,
        })?;
        let name = path.display().to_string();
        if bytes.starts_with(b"II*\0") || bytes.starts_with(b"MM\0*") {
            return Dem::from_geotiff(&bytes, &name);
        }
        let text = std::str::from_utf8(&bytes)
            .map_err(|_| bad(&name, "neither a GeoTIFF nor an ASCII grid (not UTF-8)"))?;
        Dem::parse(text, &name)
    }

    /// Reads a single-band GeoTIFF in geographic WGS84 coordinates (EPSG:4326: what SRTM and
    /// Copernicus DEM tiles are): the grid from its ModelTiepoint and ModelPixelScale tags, no
    /// data from GDAL's `GDAL_NODATA` tag. A projected GeoTIFF is an error that says how to
    /// reproject it.
    pub fn from_geotiff(bytes: &[u8], name: &str) -> Result<Dem, BakeError> {
        use tiff::decoder::{Decoder, DecodingResult};
        use tiff::tags::Tag;
        let e = |m: &dyn std::fmt::Display| bad(name, m);
        let mut d = Decoder::new(std::io::Cursor::new(bytes)).map_err(|x| e(&x))?;
        let (w, h) = d.dimensions().map_err(|x| e(&x))?;
        let (cols, rows) = (w as usize, h as usize);
        if cols < 2 || rows < 2 || cols * rows > MAX_CELLS {
            return Err(e(&format!(
                "{cols} × {rows} pixels; 2 × 2 up to {MAX_CELLS} pixels"
            )));
        }
        let keys = d
            .find_tag_unsigned_vec::<u16>(Tag::GeoKeyDirectoryTag)
            .map_err(|x| e(&x))?
            .ok_or_else(|| e(&"no GeoKeyDirectory: not a GeoTIFF"))?;
        // Key entries after the 4-value header: id, location, count, value.
        let key = |id: u16| {
            keys.get(4..)
                .unwrap_or(&[])
                .chunks_exact(4)
                .find(|k| k[0] == id && k[1] == 0)
                .map(|k| k[3])
        };
        match key(1024) {
            Some(2) => {}
            Some(1) => {
                return Err(e(
                    &"a projected GeoTIFF: reproject it to WGS84 degrees first (gdalwarp -t_srs EPSG:4326 in.tif out.tif)",
                ));
            }
            other => {
                return Err(e(&format!(
                    "GTModelType {other:?}; only geographic (2) grids are read"
                )));
            }
        }
        if let Some(gcs) = key(2048).filter(|g| *g != 4326 && *g != 32767) {
            return Err(e(&format!(
                "geographic CRS EPSG:{gcs}; only WGS84 (EPSG:4326) is read"
            )));
        }
        let pixel_is_point = key(1025) == Some(2);
        let scale = d
            .get_tag_f64_vec(Tag::ModelPixelScaleTag)
            .map_err(|x| e(&x))?;
        let tie = d
            .get_tag_f64_vec(Tag::ModelTiepointTag)
            .map_err(|x| e(&x))?;
        if scale.len() < 2 || tie.len() < 6 || !scale.iter().chain(&tie).all(|v| v.is_finite()) {
            return Err(e(
                &"ModelPixelScale or ModelTiepoint is missing or not finite",
            ));
        }
        let (dx, dy) = (scale[0], scale[1]);
        if !(dx > 0.0 && dy > 0.0 && dx <= 1.0 && dy <= 1.0) {
            return Err(e(&"pixel size must be in (0, 1] degrees"));
        }
        // Pixel (i, j) is at (lon, lat); with PixelIsArea that is the pixel's corner.
        let half = if pixel_is_point { 0.0 } else { 0.5 };
        let west = tie[3] + (half - tie[0]) * dx;
        let south = tie[4] - ((rows - 1) as f64 + half - tie[1]) * dy;
        let nodata: Option<f64> = match d.find_tag(Tag::Unknown(42113)) {
            Ok(Some(v)) => v
                .into_string()
                .ok()
                .and_then(|s| s.trim_end_matches('\0').trim().parse().ok()),
            _ => None,
        };
        let img = d.read_image().map_err(|x| e(&x))?;
        let values: Vec<f64> = match img {
            DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::F64(v) => v,
            DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
            _ => {
                return Err(e(
                    &"sample format not read (use 8/16/32-bit integers or floats)",
                ));
            }
        };
        if values.len() != cols * rows {
            return Err(e(&format!(
                "{} samples for {cols} × {rows} pixels: one band only",
                values.len()
            )));
        }
        let mut file_rows = Vec::with_capacity(values.len());
        for v in values {
            file_rows.push(if Some(v) == nodata || !v.is_finite() {
                f32::NAN
            } else if v.abs() < 20_000.0 {
                v as f32
            } else {
                return Err(e(&format!("height {v} m is not within ±20 km")));
            });
        }
        Dem::from_rows(cols, rows, (west, south), (dx, dy), file_rows, name)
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
        Dem::from_rows(cols, rows, (x, y), (dx, dy), file_rows, name)
    }

    /// A grid from its rows, the northernmost first (NaN: no data), with the longitude and
    /// latitude of its south-west cell's centre and its cell size (degrees).
    fn from_rows(
        cols: usize,
        rows: usize,
        (x, y): (f64, f64),
        (dx, dy): (f64, f64),
        file_rows: Vec<f32>,
        name: &str,
    ) -> Result<Dem, BakeError> {
        debug_assert_eq!(file_rows.len(), cols * rows);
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

    /// A GeoTIFF of `values` (rows north first) with its corner at (west, north), PixelIsArea.
    fn geotiff(
        cols: u32,
        rows: u32,
        west: f64,
        north: f64,
        cell: f64,
        model: u16,
        values: &[f32],
    ) -> Vec<u8> {
        use tiff::encoder::{TiffEncoder, colortype::Gray32Float};
        use tiff::tags::Tag;
        let mut out = std::io::Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut out).unwrap();
        let mut img = enc.new_image::<Gray32Float>(cols, rows).unwrap();
        let e = img.encoder();
        e.write_tag(Tag::ModelPixelScaleTag, &[cell, cell, 0.0][..])
            .unwrap();
        e.write_tag(
            Tag::ModelTiepointTag,
            &[0.0, 0.0, 0.0, west, north, 0.0][..],
        )
        .unwrap();
        let keys: [u16; 16] = [
            1, 1, 0, 3, 1024, 0, 1, model, 1025, 0, 1, 1, 2048, 0, 1, 4326,
        ];
        e.write_tag(Tag::GeoKeyDirectoryTag, &keys[..]).unwrap();
        e.write_tag(Tag::Unknown(42113), "-9999").unwrap();
        img.write_data(values).unwrap();
        out.into_inner()
    }

    #[test]
    fn a_geotiff_reads_as_the_same_grid_as_its_ascii_twin() {
        let vals = [4.0, 5.0, -9999.0, 1.0, 2.0, 3.0];
        let tif = geotiff(3, 2, 10.0, 51.0, 0.5, 2, &vals);
        let t = Dem::from_geotiff(&tif, "t").unwrap();
        let a = Dem::parse(GRID, "a").unwrap();
        assert_eq!(t, a);
        for (lon, lat) in [(10.3, 50.4), (10.9, 50.6), (11.2, 50.3)] {
            assert_eq!(t.height(lon, lat), a.height(lon, lat));
        }
        // A projected one says how to reproject.
        let p = geotiff(3, 2, 500000.0, 6_000_000.0, 0.5, 1, &vals);
        assert!(
            Dem::from_geotiff(&p, "p")
                .unwrap_err()
                .to_string()
                .contains("EPSG:4326")
        );
        assert!(Dem::from_geotiff(b"II*\0garbage", "g").is_err());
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
