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
//! is version 2, whose only difference is a `GEOF` section right after `PROV`. A scene stored
//! by region ([`Scene::region_level`]) is version 3: `META`, `LABL`, `ACTN`, `PROV`, `GEOF`
//! if it has a geo frame, then `RIDX` (the region index) and `RDAT` (one block per region),
//! laid out in [`super::region`]; its header checksum covers the bytes before `RDAT`, and each
//! block has its own in the index.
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
use super::region::{self, BlockContext, RegionData, RegionEntry, RegionIndex};
use super::{GeoFrame, Scene, SceneError, SceneMesh};
use glam::Vec3;
use std::io::Write;
use std::path::Path;

/// The four magic bytes.
pub const MAGIC: [u8; 4] = *b"DPSC";
/// The newest format version this build reads and writes (it reads every version from 1).
pub const FORMAT_VERSION: u32 = 3;
/// The version of scenes without a geo frame, written exactly as before version 2 existed.
pub const FORMAT_VERSION_NO_GEO: u32 = 1;
/// The version of scenes with a geo frame (a `GEOF` section).
pub const FORMAT_VERSION_GEO: u32 = 2;
/// The version of scenes stored by region (`RIDX` and `RDAT` instead of the leaf sections).
pub const FORMAT_VERSION_REGIONS: u32 = 3;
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
const RIDX: Tag = *b"RIDX";
const RDAT: Tag = *b"RDAT";
/// The sections of a version 1 file in the one order the writer writes them.
const SECTION_ORDER_V1: [Tag; 13] = [
    META, LABL, ACTN, PROV, KEYS, FLAG, LBID, COMP, AOFF, ADJN, VERT, TRIS, TLAB,
];
/// Version 2: version 1's with `GEOF` after `PROV`.
const SECTION_ORDER_V2: [Tag; 14] = [
    META, LABL, ACTN, PROV, GEOF, KEYS, FLAG, LBID, COMP, AOFF, ADJN, VERT, TRIS, TLAB,
];
/// Version 3 without and with a geo frame.
const SECTION_ORDER_V3: [Tag; 6] = [META, LABL, ACTN, PROV, RIDX, RDAT];
const SECTION_ORDER_V3_GEO: [Tag; 7] = [META, LABL, ACTN, PROV, GEOF, RIDX, RDAT];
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
fn check_canonical(
    b: &[u8],
    version: u32,
    entries: &[(Tag, u64, u64)],
    file_len: u64,
) -> Result<(), SceneError> {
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
    let order: &[Tag] = match version {
        FORMAT_VERSION_GEO => &SECTION_ORDER_V2,
        FORMAT_VERSION_REGIONS if tags.contains(&GEOF) => &SECTION_ORDER_V3_GEO,
        FORMAT_VERSION_REGIONS => &SECTION_ORDER_V3,
        _ => &SECTION_ORDER_V1,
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
    if at != file_len {
        return Err(malformed(format!(
            "the file ends at {file_len}, the last section's padding at {at}"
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

/// A container's sections after [`parse_container`]'s checks.
struct Container<'a> {
    version: u32,
    /// The sections present in the bytes given (a streaming reader's prefix stops before
    /// `RDAT`), in file order.
    table: Vec<(Tag, &'a [u8])>,
    /// Version 3: `RDAT`'s offset and length in the file.
    rdat: Option<(u64, u64)>,
}

impl<'a> Container<'a> {
    fn section(&self, tag: Tag) -> Result<&'a [u8], SceneError> {
        self.table
            .iter()
            .find(|(t, _)| *t == tag)
            .map(|(_, s)| *s)
            .ok_or_else(|| malformed(format!("missing section {}", String::from_utf8_lossy(&tag))))
    }
}

/// Checks the header, the section table, the checksum and the canonical layout of a file of
/// `file_len` bytes whose first `b.len()` bytes are `b` (all of them, or for version 3 at
/// least everything before `RDAT`).
fn parse_container(b: &[u8], file_len: u64) -> Result<Container<'_>, SceneError> {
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
    if file_size > file_len {
        return Err(SceneError::Truncated {
            need: file_size,
            have: file_len,
        });
    }
    if file_size < file_len {
        return Err(malformed(format!(
            "{} bytes after the declared end of the file",
            file_len - file_size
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
    let mut entries: Vec<(Tag, u64, u64)> = Vec::with_capacity(count);
    for i in 0..count {
        let e = HEADER_SIZE + i * SECTION_ENTRY;
        let tag: Tag = b[e..e + 4].try_into().expect("4");
        let off = u64_at(b, e + 8);
        let len = u64_at(b, e + 16);
        let end = off
            .checked_add(len)
            .filter(|&end| end <= file_len && off >= table_end as u64);
        if end.is_none() {
            return Err(malformed(format!(
                "section {} at {off}+{len} lies outside the file ({file_len} bytes)",
                String::from_utf8_lossy(&tag)
            )));
        }
        if entries.iter().any(|(t, _, _)| *t == tag) {
            return Err(malformed(format!(
                "section {} appears twice",
                String::from_utf8_lossy(&tag)
            )));
        }
        entries.push((tag, off, len));
    }
    // Version 3's checksum stops at RDAT, whose blocks carry their own.
    let rdat = entries
        .iter()
        .find(|e| e.0 == RDAT)
        .map(|&(_, off, len)| (off, len));
    let crc_end = match (version, rdat) {
        (FORMAT_VERSION_REGIONS, Some((off, _))) => off,
        (FORMAT_VERSION_REGIONS, None) => return Err(malformed("missing section RDAT")),
        _ => file_len,
    };
    if crc_end > have {
        return Err(SceneError::Truncated {
            need: crc_end,
            have,
        });
    }
    let stored = u32_at(b, 24);
    let computed = checksum(&b[..crc_end as usize]);
    if stored != computed {
        return Err(SceneError::Checksum { stored, computed });
    }
    check_canonical(b, version, &entries, file_len)?;
    let table = entries
        .iter()
        .filter(|&&(_, off, len)| off + len <= have)
        .map(|&(tag, off, len)| (tag, &b[off as usize..(off + len) as usize]))
        .collect();
    Ok(Container {
        version,
        table,
        rdat: (version == FORMAT_VERSION_REGIONS)
            .then_some(rdat)
            .flatten(),
    })
}

/// What `META`, `LABL`, `ACTN`, `PROV` and `GEOF` say: the scene-wide part of every version.
pub(crate) struct Head {
    origin: Vec3,
    cell: f32,
    depth: u32,
    n: u64,
    n_adj: u64,
    n_vert: u64,
    n_tri: u64,
    clearance: f32,
    labels: LabelSet,
    actions: Vec<String>,
    compat_source: String,
    geo: Option<GeoFrame>,
}

impl Head {
    fn block_context(&self) -> BlockContext {
        BlockContext {
            origin: self.origin,
            cell: self.cell,
            depth: self.depth,
            leaves: self.n,
            actions: self.actions.len(),
            labels: self.labels.len(),
        }
    }

    /// Root min corner, metres.
    pub(crate) fn origin(&self) -> Vec3 {
        self.origin
    }

    /// Finest voxel edge, metres.
    pub(crate) fn cell(&self) -> f32 {
        self.cell
    }

    /// Octree depth of the root.
    pub(crate) fn depth(&self) -> u32 {
        self.depth
    }

    /// The action names.
    pub(crate) fn actions(&self) -> &[String] {
        &self.actions
    }

    /// The label set.
    pub(crate) fn labels(&self) -> &LabelSet {
        &self.labels
    }

    /// An empty scene with this head's labels, actions, provenance, clearance and geo frame,
    /// on `octree` with `compat` and the mesh `pieces` (checked by [`Scene::from_parts`]).
    pub(crate) fn scene(
        &self,
        octree: Octree,
        compat: Vec<u8>,
        pieces: Vec<std::sync::Arc<SceneMesh>>,
    ) -> Result<Scene, SceneError> {
        let mut scene = Scene::from_parts(
            octree,
            self.labels.clone(),
            self.actions.clone(),
            compat,
            self.compat_source.clone(),
            SceneMesh::default(),
            self.clearance,
        )?;
        scene.mesh = super::MeshStore::pieces(pieces);
        scene.set_geo(self.geo);
        Ok(scene)
    }
}

fn parse_head(c: &Container<'_>) -> Result<Head, SceneError> {
    let m = c.section(META)?;
    if m.len() != META_SIZE {
        return Err(malformed(format!(
            "section META has {} bytes, expected {META_SIZE}",
            m.len()
        )));
    }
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
    let (label_names, prio) = decode_names(c.section(LABL)?, n_labels as usize, true)?;
    let labels = LabelSet::from_parts(label_names, prio).map_err(malformed)?;
    let (actions, _) = decode_names(c.section(ACTN)?, n_actions as usize, false)?;
    let compat_source = std::str::from_utf8(c.section(PROV)?)
        .map_err(|_| malformed("PROV is not UTF-8"))?
        .to_string();
    // check_canonical made GEOF present exactly in version 2 and optional in version 3.
    let geo = match c.section(GEOF) {
        Ok(g) => Some(decode_geo(g)?),
        Err(_) => None,
    };
    Ok(Head {
        origin,
        cell,
        depth,
        n,
        n_adj,
        n_vert,
        n_tri,
        clearance,
        labels,
        actions,
        compat_source,
        geo,
    })
}

/// Lays out a container: header, table, 8-aligned sections, and the checksum (version 3:
/// over everything before `RDAT`, its last section).
fn assemble(version: u32, sections: &[(Tag, &[u8])]) -> Vec<u8> {
    let table_end = HEADER_SIZE + sections.len() * SECTION_ENTRY;
    let mut offsets = Vec::with_capacity(sections.len());
    let mut at = table_end.next_multiple_of(8);
    for (_, data) in sections {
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
    let crc_end = match version {
        FORMAT_VERSION_REGIONS => *offsets.last().expect("RDAT"),
        _ => total,
    };
    let crc = checksum(&out[..crc_end]);
    out[24..28].copy_from_slice(&crc.to_le_bytes());
    out
}

impl Scene {
    /// `META`, `LABL`, `ACTN`, `PROV` and (with a geo frame) `GEOF`, with these totals.
    fn head_sections(&self, n_adj: usize, n_vert: usize, n_tri: usize) -> Vec<(Tag, Vec<u8>)> {
        let o = &self.octree;
        let mut meta = Vec::with_capacity(META_SIZE);
        for v in o.origin.to_array() {
            meta.extend_from_slice(&v.to_le_bytes());
        }
        meta.extend_from_slice(&o.cell.to_le_bytes());
        for v in [
            o.depth,
            o.keys.len() as u32,
            n_adj as u32,
            n_vert as u32,
            n_tri as u32,
            self.labels.len() as u32,
            self.actions.len() as u32,
        ] {
            meta.extend_from_slice(&v.to_le_bytes());
        }
        meta.extend_from_slice(&self.clearance.to_le_bytes());
        debug_assert_eq!(meta.len(), META_SIZE);
        let mut sections = vec![
            (META, meta),
            (
                LABL,
                encode_names(self.labels.names(), Some(self.labels.priorities())),
            ),
            (ACTN, encode_names(&self.actions, None)),
            (PROV, self.compat_source.as_bytes().to_vec()),
        ];
        if let Some(g) = &self.geo {
            sections.push((GEOF, encode_geo(g)));
        }
        sections
    }

    /// Serializes the scene to `.dpscene` bytes: version 3 with its regions if it has a region
    /// level ([`Scene::region_level`]), else version 1 (version 2 with a geo frame).
    pub fn to_bytes(&self) -> Vec<u8> {
        if let Some(level) = self.region_level {
            return self.part_bytes(level, 0, 1);
        }
        let o = &self.octree;
        let le64 = |v: &[u64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let le32 = |v: &[u32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let mesh = self.mesh();
        let verts: Vec<u8> = mesh
            .vertices
            .iter()
            .flat_map(|v| v.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let tris: Vec<u8> = mesh
            .triangles
            .iter()
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let mut sections =
            self.head_sections(o.adj.len(), mesh.vertices.len(), mesh.triangles.len());
        // Only a geo-registered scene needs version 2: the others stay readable by builds
        // that know only version 1.
        let version = match &self.geo {
            Some(_) => FORMAT_VERSION_GEO,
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
            (TLAB, mesh.labels.clone()),
        ]);
        let refs: Vec<(Tag, &[u8])> = sections.iter().map(|(t, d)| (*t, d.as_slice())).collect();
        assemble(version, &refs)
    }

    /// Every region's entry and block at `level` (entries with offset 0).
    fn region_blocks(&self, level: u32) -> Vec<(RegionEntry, Vec<u8>)> {
        let o = &self.octree;
        let mesh = self.mesh();
        let regions = region::partition(o, level);
        let of_tri = region::triangle_regions(o, &regions, mesh);
        let mut tris: Vec<Vec<u32>> = vec![Vec::new(); regions.len()];
        for (t, &r) in of_tri.iter().enumerate() {
            tris[r as usize].push(t as u32);
        }
        regions
            .iter()
            .zip(&tris)
            .map(|(&r, t)| region::encode_block(o, &self.compat, self.actions.len(), mesh, r, t))
            .collect()
    }

    /// Version 3 bytes holding share `part` of `parts` of the scene's regions at `level`
    /// ([`region::share_ranges`] by leaf count); part 0 of 1 is the whole scene. Every part
    /// carries the whole scene's `META` and names, so [`merge_parts`] can check them.
    pub fn part_bytes(&self, level: u32, part: u32, parts: u32) -> Vec<u8> {
        let level = level.min(self.octree.depth);
        let parts = parts.clamp(1, region::MAX_PARTS);
        let part = part.min(parts - 1);
        let blocks = self.region_blocks(level);
        let (n_adj, n_vert, n_tri) = blocks.iter().fold((0, 0, 0), |a, (e, _)| {
            (
                a.0 + e.adjacency as usize,
                a.1 + e.vertices as usize,
                a.2 + e.triangles as usize,
            )
        });
        let weights: Vec<u64> = blocks
            .iter()
            .map(|(e, _)| region::region_weight(e.leaves))
            .collect();
        let share = region::share_ranges(&weights, parts)[part as usize].clone();
        write_regions(
            self.head_sections(n_adj, n_vert, n_tri),
            level,
            part,
            parts,
            blocks[share].iter().map(|(e, b)| (*e, b.as_slice())),
        )
    }

    /// Writes the scene to `path` atomically: a temporary file in the same directory is
    /// written, flushed to disk and renamed over `path`, so a crash leaves the old file intact.
    ///
    /// A streaming scene's snapshot (with [`Scene::unknown_leaves`]) is refused: its regions
    /// not loaded would be written as solid geometry.
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        self.check_savable()?;
        write_atomic(path, &self.to_bytes())
    }

    /// An error for a streaming scene's snapshot, whose unloaded regions are placeholders.
    pub(crate) fn check_savable(&self) -> Result<(), SceneError> {
        if self.unknown.is_empty() {
            Ok(())
        } else {
            Err(SceneError::Invalid(format!(
                "this is a streaming scene's snapshot: {} regions of it are not loaded; save the scene file it streams instead",
                self.unknown.len()
            )))
        }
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
        let c = parse_container(b, b.len() as u64)?;
        let head = parse_head(&c)?;
        if c.version == FORMAT_VERSION_REGIONS {
            return from_regions(b, &c, &head);
        }
        let (n, n_adj, n_vert, n_tri) = (head.n, head.n_adj, head.n_vert, head.n_tri);
        let sized = |tag: Tag, elems: u64, elem: u64| -> Result<&[u8], SceneError> {
            let s = c.section(tag)?;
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
        // Each count is checked against the bytes present before anything is allocated from it.
        let keys_b = sized(KEYS, n, 8)?;
        let flags_b = sized(FLAG, n, 1)?;
        let lbid_b = sized(LBID, n, 1)?;
        let comp_b = sized(COMP, n, head.actions.len() as u64)?;
        let aoff_b = sized(AOFF, n + 1, 4)?;
        let adjn_b = sized(ADJN, n_adj, 4)?;
        let vert_b = sized(VERT, n_vert, 12)?;
        let tris_b = sized(TRIS, n_tri, 12)?;
        let tlab_b = sized(TLAB, n_tri, 1)?;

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
        if tlab_b.iter().any(|&l| usize::from(l) >= head.labels.len()) {
            return Err(malformed("a triangle has an unknown label id"));
        }
        let octree = Octree::from_parts(
            OctreeParts {
                origin: head.origin,
                cell: head.cell,
                depth: head.depth,
                keys,
                flags: flags_b.to_vec(),
                labels: lbid_b.to_vec(),
                adj_offsets,
                adj,
            },
            head.labels.len(),
        )
        .map_err(malformed)?;
        let mesh = SceneMesh {
            vertices,
            triangles,
            labels: tlab_b.to_vec(),
        };
        head.scene(octree, comp_b.to_vec(), vec![std::sync::Arc::new(mesh)])
    }
}

/// A version 3 file's scene: every region decoded and checked, joined in Morton order.
fn from_regions(b: &[u8], c: &Container<'_>, head: &Head) -> Result<Scene, SceneError> {
    let ctx = head.block_context();
    let (rdat_off, rdat_len) = c.rdat.expect("version 3 has RDAT");
    let index = RegionIndex::decode(c.section(RIDX)?, &ctx, rdat_len)?;
    if index.parts != 1 {
        return Err(SceneError::Invalid(format!(
            "this file is part {} of {} of a scene baked by region; join the parts with `dragonpath merge`",
            index.part + 1,
            index.parts
        )));
    }
    check_totals(&index, head)?;
    let rdat = &b[rdat_off as usize..(rdat_off + rdat_len) as usize];
    let (j, pieces) = region::join_blocks(&index, rdat, &ctx)?;
    let octree = Octree::from_parts(
        OctreeParts {
            origin: head.origin,
            cell: head.cell,
            depth: head.depth,
            keys: j.keys,
            flags: j.flags,
            labels: j.labels,
            adj_offsets: j.adj_offsets,
            adj: j.adj,
        },
        head.labels.len(),
    )
    .map_err(malformed)?;
    let mut scene = head.scene(octree, j.compat, pieces)?;
    scene.region_level = Some(index.level);
    Ok(scene)
}

/// The regions' adjacency, vertex and triangle counts add up to `META`'s.
fn check_totals(index: &RegionIndex, head: &Head) -> Result<(), SceneError> {
    let sum =
        |f: fn(&RegionEntry) -> u32| index.entries.iter().map(|e| u64::from(f(e))).sum::<u64>();
    let (a, v, t) = (
        sum(|e| e.adjacency),
        sum(|e| e.vertices),
        sum(|e| e.triangles),
    );
    if (a, v, t) != (head.n_adj, head.n_vert, head.n_tri) {
        return Err(malformed(format!(
            "the regions hold {a} adjacencies, {v} vertices, {t} triangles; META says {}, {}, {}",
            head.n_adj, head.n_vert, head.n_tri
        )));
    }
    Ok(())
}

/// A version 3 file from its head sections and the (entry, block) pairs it holds, in order;
/// the entries' offsets are set here.
fn write_regions<'b>(
    mut sections: Vec<(Tag, Vec<u8>)>,
    level: u32,
    part: u32,
    parts: u32,
    blocks: impl Iterator<Item = (RegionEntry, &'b [u8])>,
) -> Vec<u8> {
    let mut index = RegionIndex {
        level,
        part,
        parts,
        entries: Vec::new(),
    };
    let mut rdat = Vec::new();
    for (mut e, b) in blocks {
        e.offset = rdat.len() as u64;
        rdat.extend_from_slice(b);
        index.entries.push(e);
    }
    sections.push((RIDX, index.encode()));
    let refs: Vec<(Tag, &[u8])> = sections
        .iter()
        .map(|(t, d)| (*t, d.as_slice()))
        .chain(std::iter::once((RDAT, rdat.as_slice())))
        .collect();
    assemble(FORMAT_VERSION_REGIONS, &refs)
}

/// Joins the parts of a scene baked by region (`dragonpath bake --region I/N`, each a
/// version 3 file) into the whole scene's file: the same bytes a single bake writes. The parts
/// must come from one bake (identical `META`, names, provenance and geo frame), be each of the
/// `N` shares once, and together tile the scene; every block's checksum is checked. Blocks are
/// copied, not decoded.
pub fn merge_parts(parts: &[&[u8]]) -> Result<Vec<u8>, SceneError> {
    let first = parts
        .first()
        .ok_or_else(|| SceneError::Invalid("no parts to merge".into()))?;
    let c0 = parse_container(first, first.len() as u64)?;
    let head = parse_head(&c0)?;
    let ctx = head.block_context();
    let head_tags: Vec<Tag> = c0
        .table
        .iter()
        .map(|(t, _)| *t)
        .filter(|t| *t != RIDX && *t != RDAT)
        .collect();
    let mut seen: Vec<Option<usize>> = Vec::new();
    let mut level = None;
    let mut blocks: Vec<(RegionEntry, &[u8])> = Vec::new();
    for (k, b) in parts.iter().enumerate() {
        let c = parse_container(b, b.len() as u64)?;
        if c.version != FORMAT_VERSION_REGIONS {
            return Err(SceneError::Invalid(format!(
                "part file {} is a version {} scene, not a part of a bake by region",
                k + 1,
                c.version
            )));
        }
        let tags: Vec<Tag> = c
            .table
            .iter()
            .map(|(t, _)| *t)
            .filter(|t| *t != RIDX && *t != RDAT)
            .collect();
        if tags != head_tags {
            return Err(SceneError::Invalid(format!(
                "part files 1 and {} come from different bakes: one has a geo frame, the other not",
                k + 1
            )));
        }
        for tag in &head_tags {
            if c.section(*tag)? != c0.section(*tag)? {
                return Err(SceneError::Invalid(format!(
                    "part files 1 and {} come from different bakes: their {} sections differ",
                    k + 1,
                    String::from_utf8_lossy(tag)
                )));
            }
        }
        let (rdat_off, rdat_len) = c.rdat.expect("version 3 has RDAT");
        let index = RegionIndex::decode(c.section(RIDX)?, &ctx, rdat_len)?;
        if *level.get_or_insert(index.level) != index.level {
            return Err(SceneError::Invalid(format!(
                "part file {} has region level {}, part file 1 {}",
                k + 1,
                index.level,
                level.unwrap_or(0)
            )));
        }
        if seen.is_empty() {
            seen = vec![None; index.parts as usize];
        }
        if seen.len() != index.parts as usize {
            return Err(SceneError::Invalid(format!(
                "part file {} is one of {} parts, part file 1 one of {}",
                k + 1,
                index.parts,
                seen.len()
            )));
        }
        if let Some(j) = seen[index.part as usize].replace(k) {
            return Err(SceneError::Invalid(format!(
                "part files {} and {} are both part {} of {}",
                j + 1,
                k + 1,
                index.part + 1,
                index.parts
            )));
        }
        let rdat = &b[rdat_off as usize..(rdat_off + rdat_len) as usize];
        for e in index.entries {
            let block = &rdat[e.offset as usize..(e.offset + e.length) as usize];
            let mut h = crc32fast::Hasher::new();
            h.update(block);
            let computed = h.finalize();
            if computed != e.crc {
                return Err(SceneError::Checksum {
                    stored: e.crc,
                    computed,
                });
            }
            blocks.push((e, block));
        }
    }
    if let Some(p) = seen.iter().position(Option::is_none) {
        return Err(SceneError::Invalid(format!(
            "part {} of {} is missing",
            p + 1,
            seen.len()
        )));
    }
    blocks.sort_by_key(|(e, _)| e.key);
    let whole = RegionIndex {
        level: level.unwrap_or(0),
        part: 0,
        parts: 1,
        entries: blocks.iter().map(|(e, _)| *e).collect(),
    };
    whole.check_whole(&ctx)?;
    check_totals(&whole, &head)?;
    let sections: Vec<(Tag, Vec<u8>)> = head_tags
        .iter()
        .map(|t| Ok((*t, c0.section(*t)?.to_vec())))
        .collect::<Result<_, SceneError>>()?;
    Ok(write_regions(
        sections,
        whole.level,
        0,
        1,
        blocks.into_iter(),
    ))
}

/// The region index of `.dpscene` bytes with the root's min corner (metres) and finest voxel
/// edge (metres), or `None` for a version 1 or 2 file. Reads a part of a split bake too (the
/// index says which), which [`Scene::from_bytes`] refuses.
pub fn read_index(b: &[u8]) -> Result<Option<(RegionIndex, Vec3, f32)>, SceneError> {
    let c = parse_container(b, b.len() as u64)?;
    if c.version != FORMAT_VERSION_REGIONS {
        return Ok(None);
    }
    let head = parse_head(&c)?;
    let (_, rdat_len) = c.rdat.expect("version 3 has RDAT");
    let index = RegionIndex::decode(c.section(RIDX)?, &head.block_context(), rdat_len)?;
    Ok(Some((index, head.origin, head.cell)))
}

/// What a [`RegionFile`] reads from: a file, or bytes in memory.
trait ReadSeek: std::io::Read + std::io::Seek + Send {}
impl<T: std::io::Read + std::io::Seek + Send> ReadSeek for T {}

/// A version 3 scene file opened for reading region by region: the index is read and checked
/// at once, each region's block when asked (what a streaming scene does).
pub struct RegionFile {
    file: Box<dyn ReadSeek>,
    path: std::path::PathBuf,
    pub(crate) head: Head,
    index: RegionIndex,
    rdat_offset: u64,
}

impl RegionFile {
    /// Opens `path`: reads and checks the header, the names, the geo frame and the region
    /// index (their checksum included), not the blocks. A version 1 or 2 file, or a part of a
    /// split bake, is an error that says so.
    pub fn open(path: &Path) -> Result<RegionFile, SceneError> {
        let io = |op, e| SceneError::Io {
            op,
            path: path.to_path_buf(),
            source: e,
        };
        let file = std::fs::File::open(path).map_err(|e| io("opening", e))?;
        let len = file.metadata().map_err(|e| io("reading", e))?.len();
        Self::from_reader(Box::new(file), len, path)
    }

    /// [`RegionFile::open`] on bytes in memory (the same checks; for tests and fuzzing).
    pub fn from_bytes(bytes: Vec<u8>) -> Result<RegionFile, SceneError> {
        let len = bytes.len() as u64;
        Self::from_reader(
            Box::new(std::io::Cursor::new(bytes)),
            len,
            Path::new("<memory>"),
        )
    }

    fn from_reader(
        mut file: Box<dyn ReadSeek>,
        len: u64,
        path: &Path,
    ) -> Result<RegionFile, SceneError> {
        use std::io::SeekFrom;
        let io = |op, e| SceneError::Io {
            op,
            path: path.to_path_buf(),
            source: e,
        };
        if len > MAX_FILE_SIZE {
            return Err(SceneError::Limit {
                what: "scene file size",
                value: len,
                max: MAX_FILE_SIZE,
            });
        }
        let mut read = |at: u64, n: u64| -> Result<Vec<u8>, SceneError> {
            let n = n.min(len.saturating_sub(at));
            let mut buf = vec![0u8; n as usize];
            file.seek(SeekFrom::Start(at))
                .map_err(|e| io("reading", e))?;
            file.read_exact(&mut buf).map_err(|e| io("reading", e))?;
            Ok(buf)
        };
        let header = read(0, HEADER_SIZE as u64)?;
        if header.len() == HEADER_SIZE && header[0..4] == MAGIC {
            let version = u32_at(&header, 4);
            if version != FORMAT_VERSION_REGIONS
                && (FORMAT_VERSION_NO_GEO..FORMAT_VERSION).contains(&version)
            {
                return Err(SceneError::Invalid(format!(
                    "{} is a version {version} scene without regions; bake it with --region-size to stream it",
                    path.display()
                )));
            }
        }
        // The table says where RDAT starts; everything before it is read and checked.
        let count = if header.len() == HEADER_SIZE {
            (u32_at(&header, 12) as usize).min(MAX_SECTIONS)
        } else {
            0
        };
        let table = read(0, (HEADER_SIZE + count * SECTION_ENTRY) as u64)?;
        // A file shorter than its table has fewer entries than it claims: parse_container
        // below names the truncation.
        let rdat_at = (0..count)
            .map(|i| HEADER_SIZE + i * SECTION_ENTRY)
            .filter(|&e| e + SECTION_ENTRY <= table.len())
            .find(|&e| table[e..e + 4] == RDAT)
            .map_or(len, |e| u64_at(&table, e + 8).min(len));
        let prefix = read(0, rdat_at.max(table.len() as u64))?;
        let c = parse_container(&prefix, len)?;
        let head = parse_head(&c)?;
        let (rdat_offset, rdat_len) = c.rdat.expect("version 3 has RDAT");
        let index = RegionIndex::decode(c.section(RIDX)?, &head.block_context(), rdat_len)?;
        if index.parts != 1 {
            return Err(SceneError::Invalid(format!(
                "{} is part {} of {} of a scene baked by region; join the parts with `dragonpath merge`",
                path.display(),
                index.part + 1,
                index.parts
            )));
        }
        check_totals(&index, &head)?;
        Ok(RegionFile {
            file,
            path: path.to_path_buf(),
            head,
            index,
            rdat_offset,
        })
    }

    /// The region index.
    pub fn index(&self) -> &RegionIndex {
        &self.index
    }

    /// Reads, checks and decodes region `i` (an index into [`RegionIndex::entries`]).
    pub fn read_region(&mut self, i: usize) -> Result<RegionData, SceneError> {
        use std::io::SeekFrom;
        let e = *self
            .index
            .entries
            .get(i)
            .ok_or_else(|| SceneError::Invalid(format!("no region {i}")))?;
        let io = |e| SceneError::Io {
            op: "reading",
            path: self.path.clone(),
            source: e,
        };
        let mut buf = vec![0u8; e.length as usize];
        self.file
            .seek(SeekFrom::Start(self.rdat_offset + e.offset))
            .map_err(io)?;
        self.file.read_exact(&mut buf).map_err(io)?;
        region::decode_block(&buf, &e, &self.head.block_context())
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

    /// Recomputes the header checksum (version 3: over the bytes before `RDAT`).
    fn resign(b: &mut [u8]) {
        let end = if u32_at(b, 4) == FORMAT_VERSION_REGIONS {
            u64_at(b, entry(b, b"RDAT") + 8) as usize
        } else {
            b.len()
        };
        let c = checksum(&b[..end]);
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
    fn committed_fuzz_seeds_of_version_3_re_save_bit_exactly() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus/dpscene/");
        let tiny =
            Scene::from_bytes(&std::fs::read(format!("{dir}seed-tiny.dpscene")).unwrap()).unwrap();
        // The tiny scene by regions of one voxel: as many regions as it has leaves' cubes.
        let cell = tiny.octree().min_voxel();
        for (name, geo) in [
            ("seed-regions-tiny.dpscene", None),
            ("seed-regions-geo-tiny.dpscene", Some(helsinki())),
        ] {
            let mut s = tiny.with_geo(geo);
            s.set_region_size(Some(cell * 2.0));
            let want = s.to_bytes();
            let path = format!("{dir}{name}");
            if std::env::var_os("DP_BLESS_SEEDS").is_some() {
                std::fs::write(&path, &want).unwrap();
            }
            let got = std::fs::read(&path).unwrap();
            assert_eq!(got, want, "{name} is stale (DP_BLESS_SEEDS=1)");
            let back = Scene::from_bytes(&got).unwrap();
            assert_eq!(back.geo(), geo);
            assert!(region_index(&got).entries.len() > 2);
            assert_eq!(back.to_bytes(), got);
        }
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
            check_every_unwritten_byte_is_rejected(b, [b"KEYS", b"FLAG"], b"TLAB");
        }
    }

    /// Every reserved and padding byte of `b` set, `swap`'s two table entries exchanged and the
    /// last section, `last`, moved off its offset: each re-signed and rejected, naming why.
    fn check_every_unwritten_byte_is_rejected(b: &[u8], swap: [&[u8; 4]; 2], last: &[u8; 4]) {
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
        let (a, c) = (entry(b, swap[0]), entry(b, swap[1]));
        let m = edited(&|x| {
            let (ea, ec) = (x[a..a + 24].to_vec(), x[c..c + 24].to_vec());
            x[a..a + 24].copy_from_slice(&ec);
            x[c..c + 24].copy_from_slice(&ea);
        });
        assert!(m.contains("not the format's"), "{m}");
        // A section moved off the writer's offset (into the padding before it is not possible
        // without overlap, so the last one, with the file grown to keep it inside).
        let t = entry(b, last);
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
    /// The small test scene stored by regions of 16 m (a dozen regions or more).
    fn regioned() -> (&'static Scene, &'static Vec<u8>) {
        static S: OnceLock<(Scene, Vec<u8>)> = OnceLock::new();
        let (s, b) = S.get_or_init(|| {
            let mut s = Scene::from_bytes(bytes().1).unwrap();
            s.set_region_size(Some(16.0));
            let b = s.to_bytes();
            (s, b)
        });
        (s, b)
    }

    fn region_index(b: &[u8]) -> RegionIndex {
        let c = parse_container(b, b.len() as u64).unwrap();
        let head = parse_head(&c).unwrap();
        RegionIndex::decode(
            c.section(RIDX).unwrap(),
            &head.block_context(),
            c.rdat.unwrap().1,
        )
        .unwrap()
    }

    /// Triangles as corner coordinates and label, sorted: the mesh up to order.
    fn triangle_set(m: &SceneMesh) -> Vec<([u32; 9], u8)> {
        let mut v: Vec<([u32; 9], u8)> = m
            .triangles
            .iter()
            .zip(&m.labels)
            .map(|(t, &l)| {
                let c = t.map(|i| m.vertices[i as usize].to_array());
                (
                    [c[0], c[1], c[2]]
                        .concat()
                        .iter()
                        .map(|x| x.to_bits())
                        .collect::<Vec<_>>()
                        .try_into()
                        .unwrap(),
                    l,
                )
            })
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_scene_stored_by_region_loads_as_the_same_scene_and_re_saves_bit_exactly() {
        let (orig, _) = bytes();
        let (_, b) = regioned();
        assert_eq!(u32_at(b, 4), FORMAT_VERSION_REGIONS);
        let index = region_index(b);
        assert!(index.entries.len() >= 12, "{} regions", index.entries.len());
        assert_eq!((index.part, index.parts), (0, 1));
        let back = Scene::from_bytes(b).unwrap();
        assert_eq!(back.region_level(), Some(index.level));
        // Same octree, compatibility, names; the same triangles, grouped by region.
        assert!(back.octree == orig.octree && back.compat == orig.compat);
        assert_eq!(back.labels, orig.labels);
        assert_eq!(back.actions, orig.actions);
        assert_eq!(triangle_set(back.mesh()), triangle_set(orig.mesh()));
        assert_eq!(&back.to_bytes(), b);
        // Every leaf lies in the cube of its region.
        for e in &index.entries {
            for id in e.leaf_range() {
                let (code, lvl) = (back.octree.leaf_code(id), back.octree.leaf_level(id));
                assert!(
                    code >= e.code()
                        && code + crate::scene::morton::span(lvl)
                            <= e.code() + crate::scene::morton::span(e.level())
                );
            }
        }
        // And it can go back to one block.
        let mut one = back;
        one.set_region_size(None);
        assert_eq!(u32_at(&one.to_bytes(), 4), FORMAT_VERSION_NO_GEO);
    }

    #[test]
    fn parts_of_a_bake_by_region_merge_into_the_whole_file_bit_for_bit() {
        let (s, whole) = regioned();
        let level = s.region_level().unwrap();
        for parts in [1u32, 2, 4, 7] {
            let files: Vec<Vec<u8>> = (0..parts).map(|k| s.part_bytes(level, k, parts)).collect();
            // Each part holds some regions, and none loads as a scene.
            if parts > 1 {
                for f in &files {
                    assert!(!region_index(f).entries.is_empty());
                    let m = Scene::from_bytes(f).unwrap_err().to_string();
                    assert!(m.contains("dragonpath merge"), "{m}");
                }
            }
            let mut refs: Vec<&[u8]> = files.iter().map(|f| f.as_slice()).collect();
            refs.reverse(); // any order
            assert_eq!(&merge_parts(&refs).unwrap(), whole, "{parts} parts");
        }
    }

    #[test]
    fn a_merge_names_the_missing_repeated_or_foreign_part() {
        let (s, _) = regioned();
        let level = s.region_level().unwrap();
        let p: Vec<Vec<u8>> = (0..3).map(|k| s.part_bytes(level, k, 3)).collect();
        let m = merge_parts(&[&p[0], &p[2]]).unwrap_err().to_string();
        assert!(m.contains("part 2 of 3 is missing"), "{m}");
        let m = merge_parts(&[&p[0], &p[1], &p[1]]).unwrap_err().to_string();
        assert!(m.contains("both part 2 of 3"), "{m}");
        let other = s
            .with_compatibility(
                s.actions.clone(),
                &vec![0.5; s.compat.len()],
                "other".into(),
            )
            .unwrap();
        let q = other.part_bytes(level, 1, 3);
        let m = merge_parts(&[&p[0], &q, &p[2]]).unwrap_err().to_string();
        assert!(m.contains("different bakes") && m.contains("PROV"), "{m}");
        let m = merge_parts(&[&p[0], &s.part_bytes(level, 1, 4), &p[2]])
            .unwrap_err()
            .to_string();
        assert!(m.contains("one of 4 parts"), "{m}");
        let m = merge_parts(&[bytes().1]).unwrap_err().to_string();
        assert!(m.contains("not a part"), "{m}");
    }

    #[test]
    fn a_corrupt_region_block_or_index_is_caught() {
        let (_, b) = regioned();
        let rdat = u64_at(b, entry(b, b"RDAT") + 8) as usize;
        // A flipped byte in a block: its own checksum.
        let mut x = b.clone();
        x[rdat + 3] ^= 0x10;
        assert!(matches!(
            Scene::from_bytes(&x),
            Err(SceneError::Checksum { .. })
        ));
        // A flipped byte in the index: the header's checksum.
        let ridx = u64_at(b, entry(b, b"RIDX") + 8) as usize;
        let mut x = b.clone();
        x[ridx + region::INDEX_HEAD + 9] ^= 1;
        assert!(matches!(
            Scene::from_bytes(&x),
            Err(SceneError::Checksum { .. })
        ));
        // Index entries that lie, re-signed: each is named.
        let edited = |at: usize, v: &[u8]| {
            let mut x = b.clone();
            x[ridx + at..ridx + at + v.len()].copy_from_slice(v);
            resign(&mut x);
            Scene::from_bytes(&x).unwrap_err().to_string()
        };
        let e1 = region::INDEX_HEAD + 48; // the second entry
        for (at, v, want) in [
            (8usize, 3u32.to_le_bytes().to_vec(), "part"),
            (0, 40u32.to_le_bytes().to_vec(), "region level"),
            (e1 + 12, 0u32.to_le_bytes().to_vec(), "entry 1"),
            (e1 + 8, 1u32.to_le_bytes().to_vec(), "gap"),
            (
                e1 + 32,
                8u64.to_le_bytes().to_vec(),
                "the writer puts it at",
            ),
            (e1 + 40, 8u64.to_le_bytes().to_vec(), "its counts imply"),
            (e1, (u64::MAX >> 1).to_le_bytes().to_vec(), "entry 1"),
        ] {
            let m = edited(at, &v);
            assert!(m.contains(want), "{want}: {m}");
        }
        // A non-zero padding byte at the end of a block, with its CRC fixed: still rejected.
        let index = region_index(b);
        let actions = regioned().0.actions.len() as u64;
        let unpadded = |e: &RegionEntry| {
            let (n, m, v, t) = (
                e.leaves as u64,
                e.adjacency as u64,
                e.vertices as u64,
                e.triangles as u64,
            );
            8 * n + 4 * (n + 1 + m + 3 * v + 3 * t) + 2 * n + n * actions + t
        };
        let (k, e) = index
            .entries
            .iter()
            .enumerate()
            .find(|(_, e)| unpadded(e) < e.length)
            .expect("a block with padding");
        let mut x = b.clone();
        let at = rdat + (e.offset + e.length - 1) as usize;
        x[at] = 7;
        let mut h = crc32fast::Hasher::new();
        h.update(&x[rdat + e.offset as usize..rdat + (e.offset + e.length) as usize]);
        let crc = h.finalize();
        let ce = ridx + region::INDEX_HEAD + 48 * k + 28;
        x[ce..ce + 4].copy_from_slice(&crc.to_le_bytes());
        resign(&mut x);
        let m = Scene::from_bytes(&x).unwrap_err().to_string();
        assert!(m.contains("padding byte"), "{m}");
    }

    #[test]
    fn a_block_numbering_its_vertices_out_of_first_use_order_is_rejected_though_its_checksums_match()
     {
        let (s, b) = regioned();
        let index = region_index(b);
        let a = s.actions.len();
        let (k, e) = index
            .entries
            .iter()
            .enumerate()
            .find(|(_, e)| e.vertices >= 2)
            .expect("a region with triangles");
        let rdat = u64_at(b, entry(b, b"RDAT") + 8) as usize;
        let (n, m, v, t) = (
            e.leaves as usize,
            e.adjacency as usize,
            e.vertices as usize,
            e.triangles as usize,
        );
        let at = rdat + e.offset as usize;
        let verts = at + 8 * n + 4 * (n + 1) + 4 * m;
        let tris = verts + 12 * v;
        let mut x = b.clone();
        // The same geometry with vertices 0 and 1 swapped and the triangles renumbered.
        for i in 0..12 {
            x.swap(verts + i, verts + 12 + i);
        }
        for j in 0..3 * t {
            let p = tris + 4 * j;
            let id = u32_at(&x, p);
            let id = match id {
                0 => 1,
                1 => 0,
                other => other,
            };
            x[p..p + 4].copy_from_slice(&id.to_le_bytes());
        }
        let end = at + e.length as usize;
        let mut h = crc32fast::Hasher::new();
        h.update(&x[at..end]);
        let crc = h.finalize();
        let ridx = u64_at(b, entry(b, b"RIDX") + 8) as usize;
        let ce = ridx + region::INDEX_HEAD + 48 * k + 28;
        x[ce..ce + 4].copy_from_slice(&crc.to_le_bytes());
        resign(&mut x);
        let _ = a;
        let m = Scene::from_bytes(&x).unwrap_err().to_string();
        assert!(m.contains("order of first use"), "{m}");
    }

    #[test]
    fn a_region_file_shorter_than_its_table_is_an_error_not_a_panic() {
        let (_, b) = regioned();
        // The header alone, and cut anywhere in the table or before RDAT.
        let rdat = u64_at(b, entry(b, b"RDAT") + 8) as usize;
        for len in [64usize, 70, 88, 100, 200, rdat - 8, rdat, rdat + 8] {
            let e = RegionFile::from_bytes(b[..len].to_vec())
                .err()
                .expect("short file refused");
            assert!(
                matches!(e, SceneError::Truncated { .. } | SceneError::Malformed(_)),
                "{len}: {e}"
            );
        }
        // The whole file opens.
        assert!(RegionFile::from_bytes(b.clone()).is_ok());
    }

    #[test]
    fn version_3_rejects_every_byte_a_writer_leaves_zero() {
        let (_, b) = regioned();
        let last = HEADER_SIZE + (u32_at(b, 12) as usize - 1) * SECTION_ENTRY;
        assert_eq!(&b[last..last + 4], b"RDAT", "RDAT is the last section");
        check_every_unwritten_byte_is_rejected(b, [b"LABL", b"ACTN"], b"RDAT");
    }

    #[test]
    fn a_region_file_reads_each_region_as_the_whole_load_has_it() {
        let (s, b) = regioned();
        let dir = std::env::temp_dir().join(format!("dp-rf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("r.dpscene");
        std::fs::write(&p, b).unwrap();
        let mut f = RegionFile::open(&p).unwrap();
        let index = f.index().clone();
        let o = &s.octree;
        for (i, e) in index.entries.iter().enumerate() {
            let d = f.read_region(i).unwrap();
            let r = e.first_leaf as usize..(e.first_leaf + e.leaves) as usize;
            assert_eq!(d.keys, o.keys[r.clone()]);
            assert_eq!(d.flags, o.flags[r.clone()]);
            let a = o.adj_offsets[r.start] as usize..o.adj_offsets[r.end] as usize;
            assert_eq!(d.adj, o.adj[a]);
        }
        assert!(f.read_region(index.entries.len()).is_err());
        // A version 1 file, and a part, are refused with a reason.
        let q = dir.join("one.dpscene");
        std::fs::write(&q, bytes().1).unwrap();
        let m = RegionFile::open(&q).err().unwrap().to_string();
        assert!(m.contains("--region-size"), "{m}");
        std::fs::write(&q, s.part_bytes(s.region_level().unwrap(), 1, 2)).unwrap();
        let m = RegionFile::open(&q).err().unwrap().to_string();
        assert!(m.contains("dragonpath merge"), "{m}");
        std::fs::remove_dir_all(&dir).unwrap();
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
