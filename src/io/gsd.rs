//! The GSD file layer, version 2.0, written from its specification
//! (<https://gsd.readthedocs.io>, "File layer"): append-only frames of named
//! binary chunks, readable by the `gsd` Python package, HOOMD-blue and OVITO.
//!
//! Layout: a 256-byte header; an index block of 32-byte entries
//! `(frame u64, N u64, location i64, M u32, id u16, type u8, flags u8)`,
//! sorted by `(frame, id)`, unused entries all zero; a name list of
//! NUL-terminated chunk names (ids in order of first use), padded with
//! zeros to a multiple of 64 bytes; and the chunk data. A full index or
//! name list is copied to a larger block at the end of the file. All
//! integers little-endian.
//!
//! A frame is committed by writing its data, then its index entries, then
//! the header: a process killed mid-frame leaves the file readable up to
//! the previous frame. The writer's whole bookkeeping is a [`GsdState`]
//! (kept in checkpoints): [`GsdWriter::restore`] truncates the file back to
//! that state and rewrites the header, index and name list, so that a
//! resumed run writes the same bytes as an uninterrupted one.

use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

const MAGIC: u64 = 0x65DF_65DF_65DF_65DF;
const HEADER_SIZE: u64 = 256;
const ENTRY_SIZE: u64 = 32;
const NAME_BLOCK: u64 = 64;
const VERSION_2_0: u32 = 2 << 16;
const INITIAL_ENTRIES: u64 = 256;
const INITIAL_NAME_BLOCKS: u64 = 32;

/// Element types of a chunk (the GSD type ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum GsdType {
    U8 = 1,
    U16 = 2,
    U32 = 3,
    U64 = 4,
    I8 = 5,
    I16 = 6,
    I32 = 7,
    I64 = 8,
    F32 = 9,
    F64 = 10,
}

impl GsdType {
    pub fn size(self) -> usize {
        match self {
            GsdType::U8 | GsdType::I8 => 1,
            GsdType::U16 | GsdType::I16 => 2,
            GsdType::U32 | GsdType::I32 | GsdType::F32 => 4,
            GsdType::U64 | GsdType::I64 | GsdType::F64 => 8,
        }
    }

    fn from_id(id: u8) -> Option<Self> {
        use GsdType::*;
        [U8, U16, U32, U64, I8, I16, I32, I64, F32, F64]
            .into_iter()
            .find(|t| *t as u8 == id)
    }
}

/// One named `N x M` array of a frame, as little-endian bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Chunk {
    pub name: String,
    pub kind: GsdType,
    pub n: u64,
    pub m: u32,
    pub data: Vec<u8>,
}

impl Chunk {
    pub fn f32(name: &str, m: u32, values: impl IntoIterator<Item = f32>) -> Self {
        Self::from_bytes(
            name,
            GsdType::F32,
            m,
            values.into_iter().flat_map(f32::to_le_bytes),
        )
    }

    pub fn u32(name: &str, m: u32, values: impl IntoIterator<Item = u32>) -> Self {
        Self::from_bytes(
            name,
            GsdType::U32,
            m,
            values.into_iter().flat_map(u32::to_le_bytes),
        )
    }

    pub fn u64(name: &str, values: impl IntoIterator<Item = u64>) -> Self {
        Self::from_bytes(
            name,
            GsdType::U64,
            1,
            values.into_iter().flat_map(u64::to_le_bytes),
        )
    }

    pub fn u8(name: &str, values: impl IntoIterator<Item = u8>) -> Self {
        Self::from_bytes(name, GsdType::U8, 1, values)
    }

    /// Strings as an `int8` array of NUL-padded rows (the HOOMD schema's
    /// `types` and `type_shapes`).
    pub fn strings(name: &str, rows: &[String]) -> Self {
        let width = rows.iter().map(|r| r.len()).max().unwrap_or(0) + 1;
        let mut data = Vec::with_capacity(rows.len() * width);
        for r in rows {
            data.extend_from_slice(r.as_bytes());
            data.resize(data.len() + width - r.len(), 0);
        }
        Chunk {
            name: name.into(),
            kind: GsdType::I8,
            n: rows.len() as u64,
            m: width as u32,
            data,
        }
    }

    fn from_bytes(name: &str, kind: GsdType, m: u32, bytes: impl IntoIterator<Item = u8>) -> Self {
        let data: Vec<u8> = bytes.into_iter().collect();
        let row = kind.size() * m as usize;
        debug_assert_eq!(data.len() % row, 0);
        Chunk {
            name: name.into(),
            kind,
            n: (data.len() / row) as u64,
            m,
            data,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct IndexEntry {
    pub frame: u64,
    pub n: u64,
    pub location: u64,
    pub m: u32,
    pub id: u16,
    pub kind: u8,
}

impl IndexEntry {
    fn bytes(&self) -> [u8; ENTRY_SIZE as usize] {
        let mut b = [0u8; ENTRY_SIZE as usize];
        b[0..8].copy_from_slice(&self.frame.to_le_bytes());
        b[8..16].copy_from_slice(&self.n.to_le_bytes());
        b[16..24].copy_from_slice(&self.location.to_le_bytes());
        b[24..28].copy_from_slice(&self.m.to_le_bytes());
        b[28..30].copy_from_slice(&self.id.to_le_bytes());
        b[30] = self.kind;
        b[31] = 0;
        b
    }

    fn parse(b: &[u8]) -> Self {
        let u64_at = |k: usize| u64::from_le_bytes(b[k..k + 8].try_into().unwrap());
        IndexEntry {
            frame: u64_at(0),
            n: u64_at(8),
            location: u64_at(16),
            m: u32::from_le_bytes(b[24..28].try_into().unwrap()),
            id: u16::from_le_bytes(b[28..30].try_into().unwrap()),
            kind: b[30],
        }
    }
}

/// Everything the writer knows about its file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GsdState {
    pub application: String,
    pub schema: String,
    pub schema_version: (u16, u16),
    pub entries: Vec<IndexEntry>,
    pub names: Vec<String>,
    pub index_location: u64,
    pub index_allocated: u64,
    pub namelist_location: u64,
    /// In units of 64 bytes.
    pub namelist_allocated: u64,
    pub file_len: u64,
    pub frames: u64,
}

impl GsdState {
    fn header(&self) -> Vec<u8> {
        let mut h = Vec::with_capacity(HEADER_SIZE as usize);
        for v in [
            MAGIC,
            self.index_location,
            self.index_allocated,
            self.namelist_location,
            self.namelist_allocated,
        ] {
            h.extend_from_slice(&v.to_le_bytes());
        }
        let (major, minor) = self.schema_version;
        h.extend_from_slice(&(((major as u32) << 16) | minor as u32).to_le_bytes());
        h.extend_from_slice(&VERSION_2_0.to_le_bytes());
        for text in [&self.application, &self.schema] {
            let mut field = [0u8; 64];
            let b = text.as_bytes();
            let n = b.len().min(63);
            field[..n].copy_from_slice(&b[..n]);
            h.extend_from_slice(&field);
        }
        h.resize(HEADER_SIZE as usize, 0);
        h
    }

    fn namelist(&self) -> Vec<u8> {
        let mut b = Vec::new();
        for n in &self.names {
            b.extend_from_slice(n.as_bytes());
            b.push(0);
        }
        b.resize((self.namelist_allocated * NAME_BLOCK) as usize, 0);
        b
    }

    /// Bytes of the name list with `extra` more names (+1 for the final NUL).
    fn namelist_bytes_with(&self, extra: &[&str]) -> u64 {
        let used: usize = self.names.iter().map(|n| n.len() + 1).sum();
        (used + extra.iter().map(|n| n.len() + 1).sum::<usize>() + 1) as u64
    }

    fn index_block(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity((self.index_allocated * ENTRY_SIZE) as usize);
        for e in &self.entries {
            b.extend_from_slice(&e.bytes());
        }
        b.resize((self.index_allocated * ENTRY_SIZE) as usize, 0);
        b
    }
}

/// Appends frames to a GSD file.
pub struct GsdWriter {
    file: File,
    path: PathBuf,
    state: GsdState,
}

impl GsdWriter {
    /// Create (or overwrite) an empty file.
    pub fn create(
        path: &Path,
        application: &str,
        schema: &str,
        schema_version: (u16, u16),
    ) -> io::Result<Self> {
        let index_location = HEADER_SIZE;
        let namelist_location = index_location + INITIAL_ENTRIES * ENTRY_SIZE;
        let state = GsdState {
            application: application.into(),
            schema: schema.into(),
            schema_version,
            entries: Vec::new(),
            names: Vec::new(),
            index_location,
            index_allocated: INITIAL_ENTRIES,
            namelist_location,
            namelist_allocated: INITIAL_NAME_BLOCKS,
            file_len: namelist_location + INITIAL_NAME_BLOCKS * NAME_BLOCK,
            frames: 0,
        };
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(path)?;
        Self::with_metadata(file, path, state)
    }

    /// Reopen `path` as it was when the writer had `state`: data written
    /// after that is cut off and the metadata blocks rewritten.
    pub fn restore(path: &Path, state: GsdState) -> io::Result<Self> {
        let file = OpenOptions::new().read(true).write(true).open(path)?;
        let len = file.metadata()?.len();
        if len < state.file_len {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                format!(
                    "{} has {len} bytes, fewer than the {} of the checkpoint",
                    path.display(),
                    state.file_len
                ),
            ));
        }
        file.set_len(state.file_len)?;
        Self::with_metadata(file, path, state)
    }

    /// A writer on `file` with the header, index and name list of `state`
    /// written and synced.
    fn with_metadata(file: File, path: &Path, state: GsdState) -> io::Result<Self> {
        let mut w = GsdWriter {
            file,
            path: path.to_path_buf(),
            state,
        };
        w.rewrite_metadata()?;
        w.file.sync_all()?;
        Ok(w)
    }

    pub fn state(&self) -> &GsdState {
        &self.state
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flush to disk.
    pub fn sync(&self) -> io::Result<()> {
        self.file.sync_data()
    }

    /// Append one frame made of `chunks` (names unique within the frame).
    pub fn write_frame(&mut self, chunks: &[Chunk]) -> io::Result<()> {
        let new_names: Vec<&str> = {
            let mut v: Vec<&str> = Vec::new();
            for c in chunks {
                if !self.state.names.iter().any(|n| n == &c.name) && !v.contains(&c.name.as_str()) {
                    v.push(&c.name);
                }
            }
            v
        };
        if self.state.names.len() + new_names.len() > u16::MAX as usize {
            return Err(io::Error::other("GSD name list full"));
        }
        let need = self.state.namelist_bytes_with(&new_names);
        if need > self.state.namelist_allocated * NAME_BLOCK {
            // Move the name list to a larger block at the end of the file.
            let blocks = (2 * need).div_ceil(NAME_BLOCK);
            self.state.namelist_location = self.state.file_len;
            self.state.namelist_allocated = blocks;
            self.state.file_len += blocks * NAME_BLOCK;
        }
        self.state
            .names
            .extend(new_names.iter().map(|n| n.to_string()));

        let frame = self.state.frames;
        let mut new_entries = Vec::with_capacity(chunks.len());
        let mut data = Vec::new();
        for c in chunks {
            let id = self.state.names.iter().position(|n| n == &c.name).unwrap() as u16;
            new_entries.push(IndexEntry {
                frame,
                n: c.n,
                location: self.state.file_len + data.len() as u64,
                m: c.m,
                id,
                kind: c.kind as u8,
            });
            data.extend_from_slice(&c.data);
        }
        new_entries.sort_by_key(|e| e.id);
        self.write_at(self.state.file_len, &data)?;
        self.state.file_len += data.len() as u64;

        let first_new = self.state.entries.len();
        self.state.entries.extend_from_slice(&new_entries);
        // Keep one zero entry after the last one, and room for frame ids
        // (readers require frame < allocated entries).
        let needed = (self.state.entries.len() as u64 + 1).max(frame + 2);
        if needed > self.state.index_allocated {
            let mut allocated = self.state.index_allocated;
            while allocated < needed {
                allocated *= 2;
            }
            self.state.index_location = self.state.file_len;
            self.state.index_allocated = allocated;
            self.state.file_len += allocated * ENTRY_SIZE;
            let block = self.state.index_block();
            self.write_at(self.state.index_location, &block)?;
        } else {
            let bytes: Vec<u8> = new_entries.iter().flat_map(|e| e.bytes()).collect();
            self.write_at(
                self.state.index_location + first_new as u64 * ENTRY_SIZE,
                &bytes,
            )?;
        }
        if !new_names.is_empty() {
            let names = self.state.namelist();
            self.write_at(self.state.namelist_location, &names)?;
        }
        self.state.frames += 1;
        let header = self.state.header();
        self.write_at(0, &header)
    }

    fn rewrite_metadata(&mut self) -> io::Result<()> {
        let names = self.state.namelist();
        self.write_at(self.state.namelist_location, &names)?;
        let index = self.state.index_block();
        self.write_at(self.state.index_location, &index)?;
        let header = self.state.header();
        self.write_at(0, &header)
    }

    fn write_at(&mut self, at: u64, bytes: &[u8]) -> io::Result<()> {
        self.file.seek(SeekFrom::Start(at))?;
        self.file.write_all(bytes)
    }
}

/// A GSD file read back (used by the tests and `rodflow snapshot --check`).
#[derive(Debug)]
pub struct GsdFile {
    pub schema: String,
    pub frames: u64,
    names: Vec<String>,
    entries: Vec<IndexEntry>,
    bytes: Vec<u8>,
}

impl GsdFile {
    pub fn open(path: &Path) -> io::Result<Self> {
        let mut bytes = Vec::new();
        File::open(path)?.read_to_end(&mut bytes)?;
        let bad = |what: &str| io::Error::new(io::ErrorKind::InvalidData, what.to_string());
        if bytes.len() < HEADER_SIZE as usize {
            return Err(bad("shorter than a GSD header"));
        }
        let u64_at = |k: usize| u64::from_le_bytes(bytes[k..k + 8].try_into().unwrap());
        if u64_at(0) != MAGIC {
            return Err(bad("not a GSD file"));
        }
        // Checked: a corrupt header may hold any numbers.
        let span = |at: u64, count: u64, size: u64| -> Option<(usize, usize)> {
            let end = count.checked_mul(size)?.checked_add(at)?;
            (end <= bytes.len() as u64).then_some((at as usize, end as usize))
        };
        let (Some((index_location, _)), Some((names_location, end))) = (
            span(u64_at(8), u64_at(16), 32),
            span(u64_at(24), u64_at(32), NAME_BLOCK),
        ) else {
            return Err(bad("index or name list past the end of the file"));
        };
        let index_allocated = u64_at(16) as usize;
        let names: Vec<String> = bytes[names_location..end]
            .split(|b| *b == 0)
            .take_while(|n| !n.is_empty())
            .map(|n| String::from_utf8_lossy(n).into_owned())
            .collect();
        let mut entries = Vec::new();
        for k in 0..index_allocated {
            let at = index_location + k * 32;
            let e = IndexEntry::parse(&bytes[at..at + 32]);
            if e.location == 0 {
                break;
            }
            entries.push(e);
        }
        let schema_field = &bytes[112..176];
        let schema = String::from_utf8_lossy(
            &schema_field[..schema_field.iter().position(|b| *b == 0).unwrap_or(64)],
        )
        .into_owned();
        let frames = entries.last().map_or(0, |e| e.frame + 1);
        Ok(GsdFile {
            schema,
            frames,
            names,
            entries,
            bytes,
        })
    }

    /// The chunk `name` of `frame`: `(type, N, M, bytes)`.
    pub fn chunk(&self, frame: u64, name: &str) -> Option<(GsdType, u64, u32, &[u8])> {
        let id = self.names.iter().position(|n| n == name)? as u16;
        let e = self
            .entries
            .iter()
            .find(|e| e.frame == frame && e.id == id)?;
        let kind = GsdType::from_id(e.kind)?;
        let len =
            e.n.checked_mul(e.m as u64)?
                .checked_mul(kind.size() as u64)?;
        let end = e.location.checked_add(len)?;
        let range = usize::try_from(e.location).ok()?..usize::try_from(end).ok()?;
        Some((kind, e.n, e.m, self.bytes.get(range)?))
    }

    /// A `float32` chunk as values.
    pub fn f32s(&self, frame: u64, name: &str) -> Option<Vec<f32>> {
        let (kind, _, _, b) = self.chunk(frame, name)?;
        (kind == GsdType::F32).then(|| {
            b.chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(k: u32) -> Vec<Chunk> {
        vec![
            Chunk::u64("configuration/step", [k as u64 * 10]),
            Chunk::f32("particles/position", 3, (0..6).map(|i| (i + k) as f32)),
        ]
    }

    #[test]
    fn frames_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.gsd");
        let mut w = GsdWriter::create(&path, "test", "hoomd", (1, 4)).unwrap();
        // Enough frames to move the index block twice.
        for k in 0..300 {
            w.write_frame(&frame(k)).unwrap();
        }
        let f = GsdFile::open(&path).unwrap();
        assert_eq!(f.frames, 300);
        assert_eq!(f.schema, "hoomd");
        assert_eq!(
            f.f32s(299, "particles/position").unwrap(),
            (299..305).map(|v| v as f32).collect::<Vec<_>>()
        );
        let (kind, n, m, b) = f.chunk(7, "configuration/step").unwrap();
        assert_eq!((kind, n, m), (GsdType::U64, 1, 1));
        assert_eq!(u64::from_le_bytes(b.try_into().unwrap()), 70);
    }

    #[test]
    fn restore_gives_the_bytes_of_an_uninterrupted_writer() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.gsd"), dir.path().join("b.gsd"));
        let mut wa = GsdWriter::create(&a, "test", "hoomd", (1, 4)).unwrap();
        for k in 0..400 {
            wa.write_frame(&frame(k)).unwrap();
        }
        let mut wb = GsdWriter::create(&b, "test", "hoomd", (1, 4)).unwrap();
        for k in 0..100 {
            wb.write_frame(&frame(k)).unwrap();
        }
        let saved = wb.state().clone();
        // Written after the "checkpoint", including an index move, then lost.
        for k in 100..250 {
            wb.write_frame(&frame(k + 1000)).unwrap();
        }
        wb.write_frame(&[Chunk::u8("extra/name", [1])]).unwrap();
        drop(wb);
        let mut wb = GsdWriter::restore(&b, saved).unwrap();
        for k in 100..400 {
            wb.write_frame(&frame(k)).unwrap();
        }
        drop((wa, wb));
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    }
}
