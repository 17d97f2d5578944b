//! Lines of a text file by index, for readers that walk a file forward: held in memory
//! ([`Slice`]) or read from the file as they are asked for and dropped once released
//! ([`FileLines`]), so a reader of a many-snapshot file holds a few lines, not the file.

use crate::error::{Error, Result};
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Lines by 0-based index, asked for in (mostly) increasing order.
pub(crate) trait LineSource {
    /// Line `i` without its line end, `None` past the end. A line before the last
    /// [`LineSource::release`] may no longer be asked for.
    fn line(&mut self, i: usize) -> Result<Option<&str>>;
    /// Lines before `i` will not be asked for again.
    fn release(&mut self, _before: usize) {}
    /// The number of lines; exact once [`LineSource::line`] has returned `None`.
    fn count(&self) -> usize;
    /// The byte offset of the start of line `i` (a line already read), for a second pass.
    fn offset(&self, _i: usize) -> u64 {
        0
    }
}

/// Lines of a text held in memory.
pub(crate) struct Slice<'a>(pub &'a [&'a str]);

impl LineSource for Slice<'_> {
    fn line(&mut self, i: usize) -> Result<Option<&str>> {
        Ok(self.0.get(i).copied())
    }
    fn count(&self) -> usize {
        self.0.len()
    }
}

/// Lines read from a file as they are asked for (`str::lines` rules: `\n` or `\r\n` ends a
/// line, a last line without an end counts).
pub(crate) struct FileLines<R> {
    path: PathBuf,
    reader: R,
    /// Lines `first..first + held.len()`, with their byte offsets.
    held: VecDeque<(u64, String)>,
    first: usize,
    /// Byte offset of the next line to read.
    pos: u64,
    eof: bool,
    buf: Vec<u8>,
    /// The most lines held at once (what a pass cost in memory).
    peak: usize,
}

impl FileLines<BufReader<std::fs::File>> {
    /// Opens `path`.
    pub fn open(path: &Path) -> Result<Self> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        Ok(Self::new(path, BufReader::with_capacity(1 << 16, f)))
    }
}

impl<R: BufRead> FileLines<R> {
    /// Lines of `reader` (`path` names it in errors).
    pub fn new(path: &Path, reader: R) -> Self {
        FileLines {
            path: path.to_path_buf(),
            reader,
            held: VecDeque::new(),
            first: 0,
            pos: 0,
            eof: false,
            buf: Vec::new(),
            peak: 0,
        }
    }

    /// The most lines held at once so far.
    #[cfg(test)]
    pub fn peak_held(&self) -> usize {
        self.peak
    }

    /// Reads the next line into `held`; false at the end.
    fn read_one(&mut self) -> Result<bool> {
        if self.eof {
            return Ok(false);
        }
        self.buf.clear();
        let n = self
            .reader
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| Error::io(&self.path, e))?;
        if n == 0 {
            self.eof = true;
            return Ok(false);
        }
        let start = self.pos;
        self.pos += n as u64;
        let mut b = &self.buf[..];
        if let Some(x) = b.strip_suffix(b"\n") {
            b = x;
            if let Some(y) = b.strip_suffix(b"\r") {
                b = y;
            }
        }
        let line = std::str::from_utf8(b).map_err(|_| {
            Error::parse(
                &self.path,
                Some(self.first + self.held.len() + 1),
                "not UTF-8 text (binary files are not supported)",
            )
        })?;
        self.held.push_back((start, line.to_string()));
        self.peak = self.peak.max(self.held.len());
        Ok(true)
    }
}

impl<R: BufRead> LineSource for FileLines<R> {
    fn line(&mut self, i: usize) -> Result<Option<&str>> {
        assert!(
            i >= self.first,
            "line {i} was released (first held {})",
            self.first
        );
        while i >= self.first + self.held.len() {
            if !self.read_one()? {
                return Ok(None);
            }
        }
        Ok(Some(self.held[i - self.first].1.as_str()))
    }

    fn release(&mut self, before: usize) {
        while self.first < before && !self.held.is_empty() {
            self.held.pop_front();
            self.first += 1;
        }
    }

    fn count(&self) -> usize {
        self.first + self.held.len()
    }

    fn offset(&self, i: usize) -> u64 {
        match self.held.get(i.wrapping_sub(self.first)) {
            Some((o, _)) => *o,
            None => self.pos,
        }
    }
}

/// Reads `count` lines starting at byte `offset` of `path` (a second pass over a file whose
/// structure a [`FileLines`] pass has checked).
pub(crate) fn read_lines_at(path: &Path, offset: u64, count: usize) -> Result<Vec<String>> {
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    f.seek(SeekFrom::Start(offset))
        .map_err(|e| Error::io(path, e))?;
    let mut src = FileLines::new(path, BufReader::with_capacity(1 << 16, f.by_ref()));
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        match src.line(k)? {
            Some(l) => out.push(l.to_string()),
            None => {
                return Err(Error::parse(
                    path,
                    None,
                    "the file changed while it was read (fewer lines than at first)",
                ))
            }
        }
        src.release(k + 1);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_lines_follow_str_lines_and_release() {
        let text = "a\r\nbb\n\nc";
        let mut f = FileLines::new(Path::new("t"), text.as_bytes());
        let want: Vec<&str> = text.lines().collect();
        for (i, w) in want.iter().enumerate() {
            assert_eq!(f.line(i).unwrap(), Some(*w));
        }
        assert_eq!(f.line(want.len()).unwrap(), None);
        assert_eq!(f.count(), 4);
        // Byte offsets of each line's start: "a\r\n" is 3 bytes, "bb\n" 3, "\n" 1.
        assert_eq!(
            [f.offset(0), f.offset(1), f.offset(2), f.offset(3)],
            [0, 3, 6, 7]
        );
        f.release(3);
        assert_eq!(f.held.len(), 1);
        assert_eq!(f.line(3).unwrap(), Some("c"));
    }

    #[test]
    fn non_utf8_names_the_line() {
        let bytes: &[u8] = b"ok\nbad \xff\n";
        let mut f = FileLines::new(Path::new("t"), bytes);
        assert_eq!(f.line(0).unwrap(), Some("ok"));
        let e = f.line(1).unwrap_err().to_string();
        assert!(e.starts_with("t:2: not UTF-8"), "{e}");
    }
}
