//! The `.dpscene` file: little-endian, magic + version + header + section table + sections,
//! one CRC-32 over the whole file.
//!
//! ```text
//! offset size
//!  0      4  magic "DPSC"
//!  4      4  format version (u32): 1, or 2 for a scene with a geo frame
//!  8      4  header size (u32) = 64
//! 12      4  section count (u32)
//! 16      8  file size (u64), all bytes
//! 24      4  CRC-32 (IEEE) of the whole file with these 4 bytes read as zero
//! 28     36  reserved, zero
//! 64  24×n  section table: tag [u8; 4], reserved u32, offset u64, length u64
//!  …         sections, each 8-byte aligned
//! ```
//!
//! Versions: a scene without a geo frame is written as version 1, byte for byte as before
//! version 2 existed (older plugins read it, and its files re-save unchanged); a scene with one
//! is version 2, whose only difference is a `GEOF` section right after `PROV`:
//!
//! ```text
//! GEOF, 32 bytes
//!  0  8  origin latitude (f64), degrees north, [-90, 90]
//!  8  8  origin longitude (f64), degrees east, [-180, 180]
//! 16  8  origin height (f64), metres above the WGS84 ellipsoid, within ±100 km
//! 24  4  projection (u32) = 1: east-north-up on the plane tangent to WGS84 at the origin
//! 28  4  axes (u32) = 1: scene x east, y up, z south
//! ```
//!
//! Loading checks, in order: length ≥ header, magic, version, header size, file size, section
//! table bounds, checksum, the layout (every reserved and padding byte zero, the sections of
//! that version in the writer's order at the writer's offsets: a file loads only if a writer
//! could have written it), then each section's size against the counts in `META`, then the
//! octree's invariants (exact tiling in Morton order, index bounds). Nothing is allocated from a
//! size in the file before that size has been checked against the bytes actually present.

use super::labels::{LabelSet, MAX_ACTIONS, MAX_LABELS, check_name};
use super::morton::MAX_DEPTH;
use super::octree::{LeafId, Octree, OctreeParts};
use super::{GeoFrame, Scene, SceneError, SceneMesh};
use glam::Vec3;
use std::io::Write;
use std::path::Path;

/// The four magic bytes.
pub const MAGIC: [u8; 4] = *b"DPSC";
/// The newest format version this build reads and writes (it reads every version from 1).
pub const FORMAT_VERSION: u32 = 2;
/// The version of scenes without a geo frame, written exactly as before version 2 existed.
pub const FORMAT_VERSION_NO_GEO: u32 = 1;
/// The version of scenes with a geo frame (a `GEOF` section).
pub const FORMAT_VERSION_GEO: u32 = 2;
/// Bytes of the fixed header.
pub const HEADER_SIZE: usize = 64;
const SECTION_ENTRY: usize = 24;
const MAX_SECTIONS: usize = 64;
/// Largest scene file accepted, bytes (4 GiB).
pub const MAX_FILE_SIZE: u64 = 4 << 30;
const META_SIZE: usize = 48;

type Tag = [u8; 4];
const META: Tag = *b"META";
const LABL: Tag = *b"LABL";
const ACTN: Tag = *b"ACTN";
const PROV: Tag = *b"PROV";
const GEOF: Tag = *b"GEOF";
const KEYS: Tag = *b"KEYS";
const FLAG: Tag = *b"FLAG";
const LBID: Tag = *b"LBID";
const COMP: Tag = *b"COMP";
const AOFF: Tag = *b"AOFF";
const ADJN: Tag = *b"ADJN";
const VERT: Tag = *b"VERT";
const TRIS: Tag = *b"TRIS";
const TLAB: Tag = *b"TLAB";
/// The sections of a version 1 file in the one order the writer writes them.
const SECTION_ORDER_V1: [Tag; 13] = [
    META, LABL, ACTN, PROV, KEYS, FLAG, LBID, COMP, AOFF, ADJN, VERT, TRIS, TLAB,
];
/// Version 2: version 1's with `GEOF` after `PROV`.
const SECTION_ORDER_V2: [Tag; 14] = [
    META, LABL, ACTN, PROV, GEOF, KEYS, FLAG, LBID, COMP, AOFF, ADJN, VERT, TRIS, TLAB,
];
const GEOF_SIZE: usize = 32;
/// `GEOF` projection code: east-north-up on the plane tangent to WGS84 at the origin
/// (`scene::geo`). Codes are never reused; a loader rejects one it does not know.
const PROJECTION_ENU_WGS84: u32 = 1;
/// `GEOF` axes code: scene x east, y up, z south.
const AXES_EAST_UP_SOUTH: u32 = 1;

/// The `GEOF` section of a frame.
fn encode_geo(g: &GeoFrame) -> Vec<u8> {
    let mut out = Vec::with_capacity(GEOF_SIZE);
    for v in [g.lat_deg, g.lon_deg, g.height_m] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&PROJECTION_ENU_WGS84.to_le_bytes());
    out.extend_from_slice(&AXES_EAST_UP_SOUTH.to_le_bytes());
    debug_assert_eq!(out.len(), GEOF_SIZE);
    out
}

/// Parses a `GEOF` section: known codes and an origin [`GeoFrame::new`] accepts, else an
/// error naming the field.
fn decode_geo(b: &[u8]) -> Result<GeoFrame, SceneError> {
    if b.len() != GEOF_SIZE {
        return Err(malformed(format!(
            "section GEOF has {} bytes, expected {GEOF_SIZE}",
            b.len()
        )));
    }
    let f64_at = |at| f64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"));
    let projection = u32_at(b, 24);
    if projection != PROJECTION_ENU_WGS84 {
        return Err(malformed(format!(
            "GEOF projection {projection} is unknown (1: tangent-plane ENU on WGS84)"
        )));
    }
    let axes = u32_at(b, 28);
    if axes != AXES_EAST_UP_SOUTH {
        return Err(malformed(format!(
            "GEOF axes {axes} is unknown (1: x east, y up, z south)"
        )));
    }
    GeoFrame::new(f64_at(0), f64_at(8), f64_at(16))
        .map_err(|e| malformed(format!("GEOF origin: {e}")))
}

/// Rejects any byte of the container a writer would not write: non-zero reserved header and
/// table bytes, sections missing, unknown or out of order, offsets other than the writer's
/// (each section at the next 8-byte boundary), and non-zero padding. A checksummed format in
/// which some bytes mean nothing would let corruption there pass unseen. `entries` are each
/// table entry's (tag, offset, length), already checked to lie inside the file.
fn check_canonical(b: &[u8], version: u32, entries: &[(Tag, u64, u64)]) -> Result<(), SceneError> {
    let name = |t: &Tag| String::from_utf8_lossy(t).into_owned();
    if let Some(i) = (28..HEADER_SIZE).find(|&i| b[i] != 0) {
        return Err(malformed(format!(
            "header byte {i} is {:#04x}; bytes 28..64 are reserved and must be zero",
            b[i]
        )));
    }
    for (k, (tag, _, _)) in entries.iter().enumerate() {
        let e = HEADER_SIZE + k * SECTION_ENTRY;
        if u32_at(b, e + 4) != 0 {
            return Err(malformed(format!(
                "section table entry {k} ({}): its reserved field must be zero",
                name(tag)
            )));
        }
    }
    let tags: Vec<Tag> = entries.iter().map(|e| e.0).collect();
    let order: &[Tag] = if version == FORMAT_VERSION_GEO {
        &SECTION_ORDER_V2
    } else {
        &SECTION_ORDER_V1
    };
    if tags != order {
        let list = |v: &[Tag]| v.iter().map(name).collect::<Vec<_>>().join(" ");
        return Err(malformed(format!(
            "sections {} are not the format's {} (version {version})",
            list(&tags),
            list(order)
        )));
    }
    let mut at = (HEADER_SIZE + entries.len() * SECTION_ENTRY).next_multiple_of(8) as u64;
    let mut padding = Vec::new();
    let table_end = (HEADER_SIZE + entries.len() * SECTION_ENTRY) as u64;
    padding.push(table_end..at);
    for (tag, off, len) in entries {
        if *off != at {
            return Err(malformed(format!(
                "section {} at offset {off}; the writer puts it at {at}",
                name(tag)
            )));
        }
        let end = off + len;
        at = end.next_multiple_of(8);
        padding.push(end..at);
    }
    if at != b.len() as u64 {
        return Err(malformed(format!(
            "the file ends at {}, the last section's padding at {at}",
            b.len()
        )));
    }
    for r in padding {
        if let Some(i) = (r.start..r.end.min(b.len() as u64)).find(|&i| b[i as usize] != 0) {
            return Err(malformed(format!(
                "padding byte {i} is {:#04x}; padding must be zero",
                b[i as usize]
            )));
        }
    }
    Ok(())
}

fn malformed(s: impl Into<String>) -> SceneError {
    SceneError::Malformed(s.into())
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}
fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}
fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

fn checksum(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&bytes[..24]);
    h.update(&[0; 4]);
    h.update(&bytes[28..]);
    h.finalize()
}

/// Encodes names as `u8 len, bytes` each (labels also carry a priority byte first).
fn encode_names(names: &[String], priorities: Option<&[u8]>) -> Vec<u8> {
    let mut out = Vec::new();
    for (i, n) in names.iter().enumerate() {
        if let Some(p) = priorities {
            out.push(p[i]);
        }
        out.push(n.len() as u8);
        out.extend_from_slice(n.as_bytes());
    }
    out
}

fn decode_names(
    mut b: &[u8],
    count: usize,
    with_priority: bool,
) -> Result<(Vec<String>, Vec<u8>), SceneError> {
    let mut names = Vec::with_capacity(count.min(b.len()));
    let mut prio = Vec::new();
    for i in 0..count {
        if with_priority {
            let (&p, rest) = b
                .split_first()
                .ok_or_else(|| malformed(format!("name {i} truncated")))?;
            prio.push(p);
            b = rest;
        }
        let (&len, rest) = b
            .split_first()
            .ok_or_else(|| malformed(format!("name {i} truncated")))?;
        let len = len as usize;
        if rest.len() < len {
            return Err(malformed(format!("name {i} truncated")));
        }
        let s = std::str::from_utf8(&rest[..len])
            .map_err(|_| malformed(format!("name {i} is not UTF-8")))?;
        check_name(s).map_err(malformed)?;
        names.push(s.to_string());
        b = &rest[len..];
    }
    if !b.is_empty() {
        return Err(malformed("trailing bytes after names"));
    }
    Ok((names, prio))
}

impl Scene {
    /// Serializes the scene to `.dpscene` bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let o = &self.octree;
        let mut meta = Vec::with_capacity(META_SIZE);
        for v in o.origin.to_array() {
            meta.extend_from_slice(&v.to_le_bytes());
        }
        meta.extend_from_slice(&o.cell.to_le_bytes());
        for v in [
            o.depth,
            o.keys.len() as u32,
            o.adj.len() as u32,
            self.mesh().vertices.len() as u32,
            self.mesh().triangles.len() as u32,
            self.labels.len() as u32,
            self.actions.len() as u32,
        ] {
            meta.extend_from_slice(&v.to_le_bytes());
        }
        meta.extend_from_slice(&self.clearance.to_le_bytes());
        debug_assert_eq!(meta.len(), META_SIZE);

        let le64 = |v: &[u64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let le32 = |v: &[u32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let verts: Vec<u8> = self
            .mesh()
            .vertices
            .iter()
            .flat_map(|v| v.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let tris: Vec<u8> = self
            .mesh()
            .triangles
            .iter()
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let mut sections: Vec<(Tag, Vec<u8>)> = vec![
            (META, meta),
            (
                LABL,
                encode_names(self.labels.names(), Some(self.labels.priorities())),
            ),
            (ACTN, encode_names(&self.actions, None)),
            (PROV, self.compat_source.as_bytes().to_vec()),
        ];
        // Only a geo-registered scene needs version 2: the others stay readable by builds
        // that know only version 1.
        let version = match &self.geo {
            Some(g) => {
                sections.push((GEOF, encode_geo(g)));
                FORMAT_VERSION_GEO
            }
            None => FORMAT_VERSION_NO_GEO,
        };
        sections.extend([
            (KEYS, le64(&o.keys)),
            (FLAG, o.flags.clone()),
            (LBID, o.labels.clone()),
            (COMP, self.compat.clone()),
            (AOFF, le32(&o.adj_offsets)),
            (ADJN, le32(&o.adj)),
            (VERT, verts),
            (TRIS, tris),
            (TLAB, self.mesh().labels.clone()),
        ]);
        let table_end = HEADER_SIZE + sections.len() * SECTION_ENTRY;
        let mut offsets = Vec::with_capacity(sections.len());
        let mut at = table_end.next_multiple_of(8);
        for (_, data) in &sections {
            offsets.push(at);
            at = (at + data.len()).next_multiple_of(8);
        }
        let total = at;
        let mut out = vec![0u8; total];
        out[0..4].copy_from_slice(&MAGIC);
        out[4..8].copy_from_slice(&version.to_le_bytes());
        out[8..12].copy_from_slice(&(HEADER_SIZE as u32).to_le_bytes());
        out[12..16].copy_from_slice(&(sections.len() as u32).to_le_bytes());
        out[16..24].copy_from_slice(&(total as u64).to_le_bytes());
        for (i, ((tag, data), off)) in sections.iter().zip(&offsets).enumerate() {
            let e = HEADER_SIZE + i * SECTION_ENTRY;
            out[e..e + 4].copy_from_slice(tag);
            out[e + 8..e + 16].copy_from_slice(&(*off as u64).to_le_bytes());
            out[e + 16..e + 24].copy_from_slice(&(data.len() as u64).to_le_bytes());
            out[*off..*off + data.len()].copy_from_slice(data);
        }
        let crc = checksum(&out);
        out[24..28].copy_from_slice(&crc.to_le_bytes());
        out
    }

    /// Writes the scene to `path` atomically: a temporary file in the same directory is
    /// written, flushed to disk and renamed over `path`, so a crash leaves the old file intact.
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        write_atomic(path, &self.to_bytes())
    }

    /// Loads a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let io = |op, e| SceneError::Io {
            op,
            path: path.to_path_buf(),
            source: e,
        };
        let len = std::fs::metadata(path).map_err(|e| io("reading", e))?.len();
        if len > MAX_FILE_SIZE {
            return Err(SceneError::Limit {
                what: "scene file size",
                value: len,
                max: MAX_FILE_SIZE,
            });
        }
        let bytes = std::fs::read(path).map_err(|e| io("reading", e))?;
        Scene::from_bytes(&bytes)
    }

    /// Parses `.dpscene` bytes (e.g. a Unity StreamingAssets file read as bytes).
    pub fn from_bytes(b: &[u8]) -> Result<Scene, SceneError> {
        let have = b.len() as u64;
        if b.len() < HEADER_SIZE {
            if b.len() >= 4 && b[0..4] != MAGIC {
                return Err(SceneError::BadMagic {
                    found: b[0..4].try_into().expect("4"),
                });
            }
            return Err(SceneError::Truncated {
                need: HEADER_SIZE as u64,
                have,
            });
        }
        if b[0..4] != MAGIC {
            return Err(SceneError::BadMagic {
                found: b[0..4].try_into().expect("4"),
            });
        }
        let version = u32_at(b, 4);
        if !(FORMAT_VERSION_NO_GEO..=FORMAT_VERSION).contains(&version) {
            return Err(SceneError::UnsupportedVersion {
                found: version,
                supported: FORMAT_VERSION,
            });
        }
        let header_size = u32_at(b, 8) as usize;
        if header_size != HEADER_SIZE {
            return Err(malformed(format!(
                "header size {header_size}, expected {HEADER_SIZE}"
            )));
        }
        let file_size = u64_at(b, 16);
        if file_size > have {
            return Err(SceneError::Truncated {
                need: file_size,
                have,
            });
        }
        if file_size < have {
            return Err(malformed(format!(
                "{} bytes after the declared end of the file",
                have - file_size
            )));
        }
        let count = u32_at(b, 12) as usize;
        if count > MAX_SECTIONS {
            return Err(malformed(format!(
                "{count} sections, at most {MAX_SECTIONS}"
            )));
        }
        let table_end = HEADER_SIZE + count * SECTION_ENTRY;
        if table_end > b.len() {
            return Err(SceneError::Truncated {
                need: table_end as u64,
                have,
            });
        }
        let stored = u32_at(b, 24);
        let computed = checksum(b);
        if stored != computed {
            return Err(SceneError::Checksum { stored, computed });
        }
        let mut table: Vec<(Tag, &[u8])> = Vec::with_capacity(count);
        let mut entries: Vec<(Tag, u64, u64)> = Vec::with_capacity(count);
        for i in 0..count {
            let e = HEADER_SIZE + i * SECTION_ENTRY;
            let tag: Tag = b[e..e + 4].try_into().expect("4");
            let off = u64_at(b, e + 8);
            let len = u64_at(b, e + 16);
            let end = off
                .checked_add(len)
                .filter(|&end| end <= have && off >= table_end as u64);
            let Some(end) = end else {
                return Err(malformed(format!(
                    "section {} at {off}+{len} lies outside the file ({have} bytes)",
                    String::from_utf8_lossy(&tag)
                )));
            };
            if table.iter().any(|(t, _)| *t == tag) {
                return Err(malformed(format!(
                    "section {} appears twice",
                    String::from_utf8_lossy(&tag)
                )));
            }
            table.push((tag, &b[off as usize..end as usize]));
            entries.push((tag, off, len));
        }
        check_canonical(b, version, &entries)?;
        let section = |tag: Tag| -> Result<&[u8], SceneError> {
            table
                .iter()
                .find(|(t, _)| *t == tag)
                .map(|(_, s)| *s)
                .ok_or_else(|| {
                    malformed(format!("missing section {}", String::from_utf8_lossy(&tag)))
                })
        };
        let sized = |tag: Tag, elems: u64, elem: u64| -> Result<&[u8], SceneError> {
            let s = section(tag)?;
            let need = elems.saturating_mul(elem);
            if s.len() as u64 != need {
                return Err(malformed(format!(
                    "section {} has {} bytes, META implies {need}",
                    String::from_utf8_lossy(&tag),
                    s.len()
                )));
            }
            Ok(s)
        };

        let m = sized(META, 1, META_SIZE as u64)?;
        let origin = Vec3::new(f32_at(m, 0), f32_at(m, 4), f32_at(m, 8));
        let cell = f32_at(m, 12);
        let depth = u32_at(m, 16);
        let n = u32_at(m, 20) as u64;
        let n_adj = u32_at(m, 24) as u64;
        let n_vert = u32_at(m, 28) as u64;
        let n_tri = u32_at(m, 32) as u64;
        let n_labels = u32_at(m, 36) as u64;
        let n_actions = u32_at(m, 40) as u64;
        let clearance = f32_at(m, 44);
        if !(origin.is_finite()
            && cell.is_finite()
            && cell > 0.0
            && clearance.is_finite()
            && clearance >= 0.0)
        {
            return Err(malformed(
                "origin, voxel size or clearance is not a finite positive number",
            ));
        }
        if depth > MAX_DEPTH {
            return Err(malformed(format!(
                "octree depth {depth}, at most {MAX_DEPTH}"
            )));
        }
        if n_labels > MAX_LABELS as u64 || n_actions > MAX_ACTIONS as u64 {
            return Err(malformed(format!(
                "{n_labels} labels / {n_actions} actions exceed the limits"
            )));
        }
        if n == 0 {
            return Err(malformed("no leaves"));
        }
        // Each count is checked against the bytes present before anything is allocated from it.
        let keys_b = sized(KEYS, n, 8)?;
        let flags_b = sized(FLAG, n, 1)?;
        let lbid_b = sized(LBID, n, 1)?;
        let comp_b = sized(COMP, n, n_actions)?;
        let aoff_b = sized(AOFF, n + 1, 4)?;
        let adjn_b = sized(ADJN, n_adj, 4)?;
        let vert_b = sized(VERT, n_vert, 12)?;
        let tris_b = sized(TRIS, n_tri, 12)?;
        let tlab_b = sized(TLAB, n_tri, 1)?;
        let (label_names, prio) = decode_names(section(LABL)?, n_labels as usize, true)?;
        let labels = LabelSet::from_parts(label_names, prio).map_err(malformed)?;
        let (actions, _) = decode_names(section(ACTN)?, n_actions as usize, false)?;
        let compat_source = std::str::from_utf8(section(PROV)?)
            .map_err(|_| malformed("PROV is not UTF-8"))?
            .to_string();
        // check_canonical made GEOF present exactly in version 2.
        let geo = match version {
            FORMAT_VERSION_GEO => Some(decode_geo(section(GEOF)?)?),
            _ => None,
        };

        let keys: Vec<u64> = keys_b
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().expect("8")))
            .collect();
        let adj_offsets: Vec<u32> = aoff_b
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4")))
            .collect();
        let adj: Vec<LeafId> = adjn_b
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4")))
            .collect();
        let vertices: Vec<Vec3> = vert_b
            .chunks_exact(12)
            .map(|c| Vec3::new(f32_at(c, 0), f32_at(c, 4), f32_at(c, 8)))
            .collect();
        let triangles: Vec<[u32; 3]> = tris_b
            .chunks_exact(12)
            .map(|c| [u32_at(c, 0), u32_at(c, 4), u32_at(c, 8)])
            .collect();

        if triangles.iter().flatten().any(|&v| u64::from(v) >= n_vert) {
            return Err(malformed(
                "a triangle refers to a vertex that does not exist",
            ));
        }
        if !vertices.iter().all(|v| v.is_finite()) {
            return Err(malformed("a vertex is not finite"));
        }
        if tlab_b.iter().any(|&l| u64::from(l) >= n_labels) {
            return Err(malformed("a triangle has an unknown label id"));
        }
        let octree = Octree::from_parts(
            OctreeParts {
                origin,
                cell,
                depth,
                keys,
                flags: flags_b.to_vec(),
                labels: lbid_b.to_vec(),
                adj_offsets,
                adj,
            },
            n_labels as usize,
        )
        .map_err(malformed)?;
        let mesh = SceneMesh {
            vertices,
            triangles,
            labels: tlab_b.to_vec(),
        };
        let mut scene = Scene::from_parts(
            octree,
            labels,
            actions,
            comp_b.to_vec(),
            compat_source,
            mesh,
            clearance,
        )?;
        scene.set_geo(geo);
        Ok(scene)
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SceneError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| SceneError::Invalid(format!("{} is not a file path", path.display())))?;
    // Unique per process and call, so concurrent saves never share a temporary file.
    static SAVES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = SAVES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{n}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let io = |op, p: &Path, e| SceneError::Io {
        op,
        path: p.to_path_buf(),
        source: e,
    };
    let result = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(|e| io("creating", &tmp, e))?;
        f.write_all(bytes).map_err(|e| io("writing", &tmp, e))?;
        f.sync_all().map_err(|e| io("syncing", &tmp, e))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| io("renaming", path, e))?;
        // Make the rename itself durable where the platform allows opening a directory.
        if let Ok(d) = std::fs::File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(all(test, feature = "bake"))]
mod tests {
    use super::*;
    use std::sync::OnceLock;

    fn bytes() -> (&'static Scene, &'static Vec<u8>) {
        static B: OnceLock<Vec<u8>> = OnceLock::new();
        let s = &crate::testutil::small(3).scene;
        (s, B.get_or_init(|| s.to_bytes()))
    }

    fn resign(b: &mut [u8]) {
        let c = checksum(b);
        b[24..28].copy_from_slice(&c.to_le_bytes());
    }

    /// Offset of a section's table entry.
    fn entry(b: &[u8], tag: &[u8; 4]) -> usize {
        let n = u32_at(b, 12) as usize;
        (0..n)
            .map(|i| HEADER_SIZE + i * SECTION_ENTRY)
            .find(|&e| &b[e..e + 4] == tag)
            .unwrap()
    }

    #[test]
    fn save_load_round_trips_bit_exactly() {
        let (scene, b) = bytes();
        let back = Scene::from_bytes(b).unwrap();
        assert!(back == *scene);
        assert_eq!(&back.to_bytes(), b);
        let dir = std::env::temp_dir().join(format!("dp-fmt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("small.dpscene");
        scene.save(&p).unwrap();
        assert_eq!(&std::fs::read(&p).unwrap(), b);
        assert!(Scene::load(&p).unwrap() == *scene);
        // No temporary file is left behind.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn zero_length_and_truncated_data_are_truncated_errors() {
        let (_, b) = bytes();
        for len in [0, 1, 3, 4, 40, 63, 64, 200, b.len() / 2, b.len() - 1] {
            match Scene::from_bytes(&b[..len]) {
                Err(SceneError::Truncated { have, .. }) => assert_eq!(have, len as u64),
                other => panic!("length {len}: {other:?}"),
            }
        }
    }

    #[test]
    fn wrong_magic_and_version_are_named() {
        let (_, b) = bytes();
        let mut m = b.clone();
        m[0] = b'X';
        assert!(matches!(
            Scene::from_bytes(&m),
            Err(SceneError::BadMagic { .. })
        ));
        assert!(matches!(
            Scene::from_bytes(b"PK\x03\x04"),
            Err(SceneError::BadMagic { .. })
        ));
        for bad in [0u32, FORMAT_VERSION + 1, u32::MAX] {
            let mut v = b.clone();
            v[4..8].copy_from_slice(&bad.to_le_bytes());
            match Scene::from_bytes(&v) {
                Err(SceneError::UnsupportedVersion {
                    found,
                    supported: FORMAT_VERSION,
                }) if found == bad => {}
                other => panic!("{other:?}"),
            }
        }
    }

    fn helsinki() -> GeoFrame {
        GeoFrame::new(60.171_612_345_678_9, 24.944_123_456_789, 17.25).unwrap()
    }

    fn geo_bytes() -> &'static Vec<u8> {
        static B: OnceLock<Vec<u8>> = OnceLock::new();
        B.get_or_init(|| bytes().0.with_geo(Some(helsinki())).to_bytes())
    }

    fn tags(b: &[u8]) -> Vec<Tag> {
        (0..u32_at(b, 12) as usize)
            .map(|i| {
                b[HEADER_SIZE + i * SECTION_ENTRY..][..4]
                    .try_into()
                    .unwrap()
            })
            .collect()
    }

    #[test]
    fn a_geo_frame_round_trips_bit_exactly_as_version_2_with_geof_after_prov() {
        let b = geo_bytes();
        assert_eq!(u32_at(b, 4), FORMAT_VERSION_GEO);
        assert_eq!(tags(b), SECTION_ORDER_V2);
        let back = Scene::from_bytes(b).unwrap();
        let g = back.geo().expect("the geo frame survives");
        let want = helsinki();
        // Bit for bit, not approximately: f64 is stored as it is.
        for (a, w) in [
            (g.lat_deg, want.lat_deg),
            (g.lon_deg, want.lon_deg),
            (g.height_m, want.height_m),
        ] {
            assert_eq!(a.to_bits(), w.to_bits());
        }
        assert!(back == bytes().0.with_geo(Some(want)));
        assert_eq!(&back.to_bytes(), b);
        let at = u64_at(b, entry(b, b"GEOF") + 8) as usize;
        assert_eq!(u32_at(b, at + 24), PROJECTION_ENU_WGS84);
        assert_eq!(u32_at(b, at + 28), AXES_EAST_UP_SOUTH);
        // Clearing the frame gives back the version 1 bytes exactly.
        assert_eq!(&back.with_geo(None).to_bytes(), bytes().1);
    }

    /// Version 2 must not change a byte of what scenes without a geo frame were written as:
    /// older plugins read them and committed files re-save unchanged.
    #[test]
    fn scenes_without_a_geo_frame_are_still_written_as_version_1_byte_for_byte() {
        let (_, b) = bytes();
        assert_eq!(u32_at(b, 4), FORMAT_VERSION_NO_GEO);
        assert_eq!(tags(b), SECTION_ORDER_V1);
        // A file committed before version 2 existed (the fuzz seed of commit 936026b).
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/fuzz/corpus/dpscene/seed-tiny.dpscene"
        );
        let old = std::fs::read(path).unwrap();
        assert_eq!(u32_at(&old, 4), 1);
        let s = Scene::from_bytes(&old).unwrap();
        assert!(s.geo().is_none());
        assert_eq!(s.to_bytes(), old);
    }

    /// The fuzz target's seeds of both versions load and re-save bit-exactly; the geo seed is
    /// the tiny seed with a frame (`DP_BLESS_SEEDS=1` rewrites it).
    #[test]
    fn committed_fuzz_seeds_of_both_versions_re_save_bit_exactly() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus/dpscene/");
        let tiny = std::fs::read(format!("{dir}seed-tiny.dpscene")).unwrap();
        let want = Scene::from_bytes(&tiny)
            .unwrap()
            .with_geo(Some(helsinki()))
            .to_bytes();
        let geo_path = format!("{dir}seed-geo-tiny.dpscene");
        if std::env::var_os("DP_BLESS_SEEDS").is_some() {
            std::fs::write(&geo_path, &want).unwrap();
        }
        let geo = std::fs::read(&geo_path).unwrap();
        assert_eq!(
            geo, want,
            "seed-geo-tiny.dpscene is stale (DP_BLESS_SEEDS=1)"
        );
        let s = Scene::from_bytes(&geo).unwrap();
        assert_eq!(s.geo(), Some(helsinki()));
        assert_eq!(s.to_bytes(), geo);
    }

    #[test]
    fn a_geof_section_in_version_1_or_its_absence_in_version_2_is_malformed() {
        let with_version = |b: &[u8], v: u32| {
            let mut x = b.to_vec();
            x[4..8].copy_from_slice(&v.to_le_bytes());
            resign(&mut x);
            Scene::from_bytes(&x).unwrap_err()
        };
        for (e, v) in [
            (with_version(geo_bytes(), 1), 1),
            (with_version(bytes().1, 2), 2),
        ] {
            assert!(matches!(e, SceneError::Malformed(_)), "{e:?}");
            let m = e.to_string();
            assert!(
                m.contains("not the format's") && m.contains(&format!("(version {v})")),
                "{m}"
            );
        }
    }

    #[test]
    fn new_compatibility_keeps_the_geo_frame() {
        let s = bytes().0.with_geo(Some(helsinki()));
        let n = s.octree().leaf_count();
        let z = s
            .with_compatibility(vec!["perch".into()], &vec![0.5; n], "test".into())
            .unwrap();
        assert_eq!(z.geo(), Some(helsinki()));
    }

    #[test]
    fn corrupt_geo_fields_are_rejected_naming_the_field() {
        let b = geo_bytes();
        let at = u64_at(b, entry(b, b"GEOF") + 8) as usize;
        let with = |off: usize, v: &[u8]| {
            let mut x = b.clone();
            x[at + off..at + off + v.len()].copy_from_slice(v);
            resign(&mut x);
            match Scene::from_bytes(&x) {
                Err(e @ SceneError::Malformed(_)) => e.to_string(),
                other => panic!("{other:?}"),
            }
        };
        let cases: [(usize, Vec<u8>, &str); 9] = [
            (0, 90.5f64.to_le_bytes().to_vec(), "latitude"),
            (0, f64::NAN.to_le_bytes().to_vec(), "latitude"),
            (8, (-180.01f64).to_le_bytes().to_vec(), "longitude"),
            (8, f64::INFINITY.to_le_bytes().to_vec(), "longitude"),
            (16, 1e6f64.to_le_bytes().to_vec(), "height"),
            (24, 0u32.to_le_bytes().to_vec(), "projection 0 is unknown"),
            (24, 2u32.to_le_bytes().to_vec(), "projection 2 is unknown"),
            (28, 0u32.to_le_bytes().to_vec(), "axes 0 is unknown"),
            (28, 7u32.to_le_bytes().to_vec(), "axes 7 is unknown"),
        ];
        for (off, v, want) in cases {
            let m = with(off, &v);
            assert!(m.contains("GEOF") && m.contains(want), "{want}: {m}");
        }
    }

    #[test]
    fn flipped_bytes_fail_the_checksum() {
        let (_, b) = bytes();
        for at in [28, 70, 200, b.len() / 3, b.len() / 2, b.len() - 9] {
            let mut f = b.clone();
            f[at] ^= 0x10;
            assert!(
                matches!(Scene::from_bytes(&f), Err(SceneError::Checksum { .. })),
                "byte {at}"
            );
        }
        let mut c = b.clone();
        c[25] ^= 1;
        assert!(matches!(
            Scene::from_bytes(&c),
            Err(SceneError::Checksum { .. })
        ));
    }

    #[test]
    fn header_sizes_that_lie_are_malformed_not_allocations() {
        let (_, b) = bytes();
        let lie = |edit: &dyn Fn(&mut Vec<u8>)| {
            let mut x = b.clone();
            edit(&mut x);
            resign(&mut x);
            Scene::from_bytes(&x)
        };
        let err = |r: Result<Scene, SceneError>| r.unwrap_err().to_string();
        // Header size field.
        assert!(
            err(lie(&|x| x[8..12].copy_from_slice(&1000u32.to_le_bytes()))).contains("header size")
        );
        // File size larger than the data / smaller than the data.
        let big = lie(&|x| x[16..24].copy_from_slice(&u64::MAX.to_le_bytes()));
        assert!(matches!(big, Err(SceneError::Truncated { .. })));
        assert!(
            err(lie(&|x| {
                x.extend_from_slice(&[0; 8]);
            }))
            .contains("after the declared end")
        );
        // Section count far beyond the table.
        assert!(
            err(lie(&|x| x[12..16].copy_from_slice(&u32::MAX.to_le_bytes()))).contains("sections")
        );
        // A section length running past the end of the file.
        let e = entry(b, b"KEYS");
        assert!(
            err(lie(
                &|x| x[e + 16..e + 24].copy_from_slice(&u64::MAX.to_le_bytes())
            ))
            .contains("outside the file")
        );
        // META claims four billion leaves: refused by size, nothing allocated from it.
        let meta = u64_at(b, entry(b, b"META") + 8) as usize;
        assert!(
            err(lie(
                &|x| x[meta + 20..meta + 24].copy_from_slice(&u32::MAX.to_le_bytes())
            ))
            .contains("META implies")
        );
        // A missing (renamed) section.
        let t = entry(b, b"ADJN");
        assert!(err(lie(&|x| x[t..t + 4].copy_from_slice(b"XXXX"))).contains("XXXX"));
    }

    /// Issue 20: the fuzzer found a file with a valid checksum whose header bytes 33–38 held
    /// values no writer writes; it loaded, and re-saving it did not give back its bytes.
    #[test]
    fn bytes_a_writer_leaves_zero_are_rejected_even_with_a_valid_checksum() {
        // Both versions: version 2's GEOF must not open a gap a writer would not leave.
        for b in [bytes().1, geo_bytes()] {
            check_every_unwritten_byte_is_rejected(b);
        }
    }

    fn check_every_unwritten_byte_is_rejected(b: &[u8]) {
        let edited = |edit: &dyn Fn(&mut Vec<u8>)| {
            let mut x = b.to_vec();
            edit(&mut x);
            resign(&mut x);
            Scene::from_bytes(&x).unwrap_err().to_string()
        };
        for i in 28..HEADER_SIZE {
            let m = edited(&|x| x[i] = 0x5A);
            assert!(
                m.contains(&format!("header byte {i}")) && m.contains("reserved"),
                "{m}"
            );
        }
        let n = u32_at(b, 12) as usize;
        for k in 0..n {
            let e = HEADER_SIZE + k * SECTION_ENTRY;
            let m = edited(&|x| x[e + 5] = 1);
            assert!(m.contains(&format!("entry {k}")), "{m}");
        }
        // Every padding byte: after the table and after each section whose length is not a
        // multiple of 8.
        let mut pads = Vec::new();
        let mut end = HEADER_SIZE + n * SECTION_ENTRY;
        for k in 0..n {
            let e = HEADER_SIZE + k * SECTION_ENTRY;
            let off = u64_at(b, e + 8) as usize;
            pads.extend(end..off);
            end = off + u64_at(b, e + 16) as usize;
        }
        pads.extend(end..b.len());
        assert!(!pads.is_empty(), "the test scene has padding");
        for &i in &pads {
            let m = edited(&|x| x[i] = 1);
            assert!(m.contains(&format!("padding byte {i}")), "{m}");
        }
        // Two sections swapped in the table (each still pointing at its own bytes).
        let (a, c) = (entry(b, b"KEYS"), entry(b, b"FLAG"));
        let m = edited(&|x| {
            let (ea, ec) = (x[a..a + 24].to_vec(), x[c..c + 24].to_vec());
            x[a..a + 24].copy_from_slice(&ec);
            x[c..c + 24].copy_from_slice(&ea);
        });
        assert!(m.contains("not the format's"), "{m}");
        // A section moved off the writer's offset (into the padding before it is not possible
        // without overlap, so the last one, with the file grown to keep it inside).
        let t = entry(b, b"TLAB");
        let m = edited(&|x| {
            let off = u64_at(x, t + 8);
            x[t + 8..t + 16].copy_from_slice(&(off + 8).to_le_bytes());
            x.extend_from_slice(&[0; 8]);
            let len = x.len() as u64;
            x[16..24].copy_from_slice(&len.to_le_bytes());
        });
        assert!(m.contains("the writer puts it at"), "{m}");
        // And the writer's own bytes still load.
        assert!(Scene::from_bytes(b).is_ok());
    }

    #[test]
    fn corrupt_content_with_a_valid_checksum_is_caught_by_validation() {
        let (_, b) = bytes();
        let sec = |tag: &[u8; 4]| u64_at(b, entry(b, tag) + 8) as usize;
        let with = |at: usize, v: &[u8]| {
            let mut x = b.clone();
            x[at..at + v.len()].copy_from_slice(v);
            resign(&mut x);
            Scene::from_bytes(&x).unwrap_err().to_string()
        };
        assert!(with(sec(b"KEYS") + 8, &u64::MAX.to_le_bytes()).contains("tiling"));
        assert!(with(sec(b"ADJN"), &u32::MAX.to_le_bytes()).contains("does not exist"));
        assert!(with(sec(b"TRIS"), &u32::MAX.to_le_bytes()).contains("vertex that does not exist"));
        assert!(with(sec(b"FLAG"), &[0x80]).contains("flag"));
        assert!(with(sec(b"VERT"), &f32::NAN.to_le_bytes()).contains("not finite"));
        assert!(with(sec(b"META") + 12, &(-1.0f32).to_le_bytes()).contains("voxel size"));
        assert!(with(sec(b"LABL") + 1, &[200]).contains("truncated"));
    }
}

#[cfg(all(test, feature = "bake"))]
mod concurrent_save_tests {
    use crate::bake::procedural::{Preset, generate};
    use crate::bake::{BakeParams, bake};
    use crate::scene::Scene;

    #[test]
    fn concurrent_saves_to_one_path_never_leave_a_broken_file() {
        let scene = bake(&generate(Preset::Small, 8), &BakeParams::default(), None).unwrap();
        let dir = std::env::temp_dir().join(format!("dp-concurrent-save-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.dpscene");
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| {
                    for _ in 0..5 {
                        scene.save(&path).unwrap();
                    }
                });
            }
        });
        assert!(Scene::load(&path).unwrap() == scene);
        // Every temporary file was renamed into place: only the scene remains.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
