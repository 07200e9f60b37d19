//! Streaming OSM XML reader on quick-xml (plain, `.gz` or `.bz2`, detected from the magic
//! bytes). Errors give the line and column in the (decompressed) XML.

use super::{classify, Classified, IdMap, IdSet, RawOsm};
use crate::{Error, ProfileRules, Result};
use quick_xml::events::{BytesStart, Event};
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// Open `path`, transparently decompressing gzip or bzip2 by their magic bytes.
///
/// Only regular files are read (a device such as `/dev/zero` is refused); a compressed
/// stream is capped at [`outputs::input::max_decompressed_bytes`], and any stream fails once
/// it runs [`MAX_MARKUP_GAP`] bytes without XML markup (see [`MarkupGuard`]).
pub fn open_decompressed(path: &Path) -> Result<Box<dyn BufRead>> {
    outputs::check_regular(path)?;
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut r = BufReader::with_capacity(1 << 16, f);
    let head = r.fill_buf().map_err(|e| Error::io(path, e))?;
    let inner: Box<dyn Read> = if head.starts_with(&[0x1f, 0x8b]) {
        Box::new(outputs::LimitedReader::decompressed(
            flate2::bufread::MultiGzDecoder::new(r),
            path,
        ))
    } else if head.starts_with(b"BZh") {
        Box::new(outputs::LimitedReader::decompressed(
            bzip2::bufread::MultiBzDecoder::new(r),
            path,
        ))
    } else {
        Box::new(r)
    };
    Ok(Box::new(BufReader::with_capacity(
        1 << 16,
        MarkupGuard::new(inner),
    )))
}

/// Decompress in-memory bytes (gzip/bzip2 by magic bytes, else plain), with the same
/// limits as [`open_decompressed`]; `name` names them in errors.
pub fn decompressed_bytes<'a>(bytes: &'a [u8], name: &Path) -> Box<dyn BufRead + 'a> {
    let inner: Box<dyn Read + 'a> = if bytes.starts_with(&[0x1f, 0x8b]) {
        Box::new(outputs::LimitedReader::decompressed(
            flate2::bufread::MultiGzDecoder::new(bytes),
            name,
        ))
    } else if bytes.starts_with(b"BZh") {
        Box::new(outputs::LimitedReader::decompressed(
            bzip2::bufread::MultiBzDecoder::new(bytes),
            name,
        ))
    } else {
        Box::new(bytes)
    };
    Box::new(BufReader::new(MarkupGuard::new(inner)))
}

/// Longest run of bytes without `<` or `>` that the XML reader accepts: 16 MiB. OSM XML
/// has short elements (a tag value is at most 255 characters); the XML parser buffers a
/// whole text or tag, so without this bound 2 GiB of spaces (a 2 MB gzip file) would be
/// held in memory at once.
pub const MAX_MARKUP_GAP: u64 = 16 << 20;

/// A reader that fails once [`MAX_MARKUP_GAP`] bytes pass without a `<` or `>`.
pub struct MarkupGuard<R> {
    inner: R,
    gap: u64,
    offset: u64,
}

impl<R: Read> MarkupGuard<R> {
    /// Guard `inner`.
    pub fn new(inner: R) -> Self {
        Self {
            inner,
            gap: 0,
            offset: 0,
        }
    }
}

impl<R: Read> Read for MarkupGuard<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let chunk = &buf[..n];
        match memchr::memrchr2(b'<', b'>', chunk) {
            Some(i) => self.gap = (n - 1 - i) as u64,
            None => self.gap += n as u64,
        }
        self.offset += n as u64;
        if self.gap > MAX_MARKUP_GAP {
            return Err(std::io::Error::other(MarkupGap {
                gap: self.gap,
                offset: self.offset,
            }));
        }
        Ok(n)
    }
}

/// The I/O error of [`MarkupGuard`]: `gap` bytes without markup before byte `offset` of the
/// decompressed stream (carried typed, so the parse error names that offset, not the XML
/// reader's position, which has not moved past the text it was buffering).
#[derive(Debug)]
pub struct MarkupGap {
    /// Bytes since the last `<` or `>`.
    pub gap: u64,
    /// Decompressed bytes read when the guard fired.
    pub offset: u64,
}

impl std::fmt::Display for MarkupGap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "no XML markup in the {} bytes before it: not OSM XML (limit {MAX_MARKUP_GAP} bytes between tags)",
            self.gap
        )
    }
}

impl std::error::Error for MarkupGap {}

/// The [`MarkupGap`] inside an XML reader's error, if that is what it is.
fn markup_gap(e: &quick_xml::Error) -> Option<&MarkupGap> {
    match e {
        quick_xml::Error::Io(io) => io.get_ref()?.downcast_ref::<MarkupGap>(),
        _ => None,
    }
}

/// A way to (re)open the decompressed XML stream: pass 1, pass 2 and error positions.
pub trait Source {
    /// A fresh reader from the start of the decompressed XML.
    fn open(&self) -> Result<Box<dyn BufRead + '_>>;
    /// The name used in errors.
    fn name(&self) -> &Path;
}

/// A file on disk.
pub struct FileSource<'a>(pub &'a Path);
impl Source for FileSource<'_> {
    fn open(&self) -> Result<Box<dyn BufRead + '_>> {
        open_decompressed(self.0)
    }
    fn name(&self) -> &Path {
        self.0
    }
}

/// Bytes in memory (named for errors).
pub struct BytesSource<'a>(pub &'a [u8], pub &'a Path);
impl Source for BytesSource<'_> {
    fn open(&self) -> Result<Box<dyn BufRead + '_>> {
        Ok(decompressed_bytes(self.0, self.1))
    }
    fn name(&self) -> &Path {
        self.1
    }
}

/// `line L, column C` of a byte offset in the decompressed stream (re-reads up to it).
fn position(src: &dyn Source, offset: u64) -> String {
    let Ok(mut r) = src.open() else {
        return format!("byte offset {offset}");
    };
    let (mut line, mut col, mut seen) = (1u64, 1u64, 0u64);
    let mut buf = [0u8; 1 << 15];
    'outer: while seen < offset {
        let n = match r.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => n,
        };
        for &b in &buf[..n] {
            if seen >= offset {
                break 'outer;
            }
            seen += 1;
            if b == b'\n' {
                line += 1;
                col = 1;
            } else {
                col += 1;
            }
        }
    }
    format!("line {line}, column {col} (byte offset {offset})")
}

pub(crate) struct Pass<'a> {
    src: &'a dyn Source,
    reader: quick_xml::Reader<Box<dyn BufRead + 'a>>,
}

impl<'a> Pass<'a> {
    pub(crate) fn new(src: &'a dyn Source) -> Result<Self> {
        let reader = quick_xml::Reader::from_reader(src.open()?);
        Ok(Self { src, reader })
    }

    pub(crate) fn err(&self, offset: u64, msg: impl Into<String>) -> Error {
        Error::parse(self.src.name(), position(self.src, offset), msg)
    }

    /// Run over every element; `f(event kind, element)` with kind 0 = start, 1 = empty,
    /// 2 = end (of `<way>` only); `f` returns `true` to stop early. Checks the document has an
    /// `<osm>` root and is not truncated (when run to the end).
    pub(crate) fn run(
        &mut self,
        mut f: impl FnMut(&mut Self, u8, &BytesStart<'_>, u64) -> Result<bool>,
    ) -> Result<()> {
        let mut buf = Vec::with_capacity(1024);
        let mut depth = 0usize;
        let mut saw_root = false;
        loop {
            let at = self.reader.buffer_position();
            let ev = match self.reader.read_event_into(&mut buf) {
                Ok(ev) => ev,
                Err(e) => {
                    if let Some(g) = markup_gap(&e) {
                        return Err(Error::parse(
                            self.src.name(),
                            format!("byte offset {} of the decompressed XML", g.offset),
                            g.to_string(),
                        ));
                    }
                    let off = self.reader.error_position();
                    return Err(self.err(off, format!("malformed XML: {e}")));
                }
            };
            match ev {
                Event::Start(e) => {
                    if depth == 0 {
                        if e.name().as_ref() != "osm" {
                            return Err(self.err(
                                at,
                                format!("root element is <{}>, expected <osm>", e.name().as_ref()),
                            ));
                        }
                        saw_root = true;
                    }
                    depth += 1;
                    if f(self, 0, &e, at)? {
                        return Ok(());
                    }
                }
                Event::Empty(e) => {
                    if depth == 0 {
                        if e.name().as_ref() == "osm" {
                            saw_root = true;
                        } else {
                            return Err(self.err(
                                at,
                                format!("root element is <{}>, expected <osm>", e.name().as_ref()),
                            ));
                        }
                    }
                    if f(self, 1, &e, at)? {
                        return Ok(());
                    }
                }
                Event::End(e) => {
                    depth = depth.saturating_sub(1);
                    if e.name().as_ref() == "way" && f(self, 2, &BytesStart::new("way"), at)? {
                        return Ok(());
                    }
                }
                Event::Eof => {
                    let end = self.reader.buffer_position();
                    if !saw_root {
                        let what = if end == 0 {
                            "empty file"
                        } else {
                            "no <osm> element"
                        };
                        return Err(self.err(end, format!("{what}: not an OSM XML document")));
                    }
                    if depth > 0 {
                        return Err(self.err(
                            end,
                            "unexpected end of file: the XML is truncated (unclosed elements)",
                        ));
                    }
                    return Ok(());
                }
                _ => {}
            }
            buf.clear();
        }
    }
}

pub(crate) fn attr<'b>(
    p: &Pass<'_>,
    e: &'b BytesStart<'_>,
    key: &str,
    at: u64,
) -> Result<Option<std::borrow::Cow<'b, str>>> {
    for a in e.attributes() {
        let a = a.map_err(|err| p.err(at, format!("bad attribute: {err}")))?;
        if a.key.as_ref() == key {
            let v = a
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|err| p.err(at, format!("bad attribute value: {err}")))?;
            return Ok(Some(v));
        }
    }
    Ok(None)
}

/// A raw attribute value (no entity expansion: ids and coordinates are plain numbers).
fn raw_attr<'b>(
    p: &Pass<'_>,
    e: &'b BytesStart<'_>,
    key: &str,
    at: u64,
) -> Result<Option<std::borrow::Cow<'b, str>>> {
    for a in e.attributes().with_checks(false) {
        let a = a.map_err(|err| p.err(at, format!("bad attribute: {err}")))?;
        if a.key.as_ref() == key {
            return Ok(Some(a.value));
        }
    }
    Ok(None)
}

pub(crate) fn num<T: std::str::FromStr>(
    p: &Pass<'_>,
    e: &BytesStart<'_>,
    key: &str,
    at: u64,
) -> Result<T> {
    let v = raw_attr(p, e, key, at)?
        .ok_or_else(|| p.err(at, format!("<{}> without `{key}`", e.name().as_ref())))?;
    v.trim().parse().map_err(|_| {
        p.err(
            at,
            format!("<{}> has {key}=\"{v}\", not a number", e.name().as_ref()),
        )
    })
}

/// Read the kept ways and their nodes' coordinates (two passes) from a file.
pub fn read(path: &Path, rules: &ProfileRules) -> Result<RawOsm> {
    read_source(&FileSource(path), rules)
}

/// [`read`] from any [`Source`].
pub fn read_source(src: &dyn Source, rules: &ProfileRules) -> Result<RawOsm> {
    let mut raw = RawOsm::default();
    // Pass 1: ways.
    let mut p = Pass::new(src)?;
    let mut cur: OpenWay = None;
    // Where the nodes end: the first <way>/<relation>, if no <node> follows it.
    let mut nodes_end: Option<u64> = None;
    let mut node_after_way = false;
    p.run(|p, kind, e, at| {
        let name = e.name();
        match (kind, name.as_ref()) {
            (0 | 1, "node") if nodes_end.is_some() => node_after_way = true,
            (0 | 1, "relation") => {
                nodes_end.get_or_insert(at);
            }
            (0 | 1, "way") => {
                nodes_end.get_or_insert(at);
                let id: i64 = num(p, e, "id", at)?;
                cur = Some((id, at, Vec::new(), Vec::new()));
                if kind == 1 {
                    finish_way(p, rules, &mut raw, cur.take())?;
                }
            }
            (0 | 1, "nd") => {
                if let Some(w) = cur.as_mut() {
                    w.2.push(num(p, e, "ref", at)?);
                }
            }
            (0 | 1, "tag") => {
                if let Some(w) = cur.as_mut() {
                    let k = attr(p, e, "k", at)?
                        .ok_or_else(|| p.err(at, "<tag> without `k`"))?
                        .into_owned();
                    let v = attr(p, e, "v", at)?
                        .ok_or_else(|| p.err(at, "<tag> without `v`"))?
                        .into_owned();
                    w.3.push((k, v));
                }
            }
            (2, "way") => finish_way(p, rules, &mut raw, cur.take())?,
            _ => {}
        }
        Ok(false)
    })?;
    let stop_at = if node_after_way { None } else { nodes_end };
    if raw.ways.is_empty() {
        return Ok(raw);
    }
    // Pass 2: the needed nodes.
    let needed: IdSet = raw.needed();
    let mut coords = IdMap::with_capacity_and_hasher(needed.len(), Default::default());
    let mut p = Pass::new(src)?;
    p.run(|p, kind, e, at| {
        if stop_at.is_some_and(|s| at >= s) {
            return Ok(true); // every node is before the ways (the usual OSM order)
        }
        if kind != 2 && e.name().as_ref() == "node" {
            let id: i64 = num(p, e, "id", at)?;
            if needed.contains(&id) {
                let lat: f64 = num(p, e, "lat", at)?;
                let lon: f64 = num(p, e, "lon", at)?;
                if !(lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0)
                {
                    return Err(p.err(
                        at,
                        format!("node {id} has lat/lon {lat},{lon} out of range"),
                    ));
                }
                // A node defined twice would silently move every edge through it.
                if coords.insert(id, (lat, lon)).is_some() {
                    return Err(p.err(
                        at,
                        format!("node {id} is defined a second time; node ids must be unique"),
                    ));
                }
            }
        }
        Ok(false)
    })?;
    raw.coords = coords;
    Ok(raw)
}

type OpenWay = Option<(i64, u64, Vec<i64>, Vec<(String, String)>)>;

fn finish_way(p: &Pass<'_>, rules: &ProfileRules, raw: &mut RawOsm, w: OpenWay) -> Result<()> {
    let Some((id, at, refs, tags)) = w else {
        return Ok(());
    };
    raw.ways_seen += 1;
    let t: Vec<(&str, &str)> = tags.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    match classify(rules, id, refs, &t) {
        Classified::Road(w) => {
            if w.nodes.is_empty() {
                return Err(p.err(
                    at,
                    format!(
                        "way {id} is a road under the `{}` profile but has no nodes",
                        rules.name
                    ),
                ));
            }
            raw.ways.push(w);
        }
        Classified::Area(tag, refs) => raw.areas.push((tag, refs)),
        Classified::Skip => {}
    }
    Ok(())
}
