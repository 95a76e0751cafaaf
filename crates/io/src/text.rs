//! Shared helpers of the text formats: lines with numbers, whitespace tokens, numbers.

/// Iterates the lines of a byte buffer as `(line number, bytes)`, 1-based, without the `\n`
/// (a trailing `\r` is whitespace to the tokenizer). Bytes, not `str`: a stray non-UTF-8 byte
/// in a comment must not fail the file.
pub(crate) fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    bytes.split(|&b| b == b'\n').enumerate().map(|(i, line)| (i + 1, line))
}

/// The whitespace-separated tokens of a line.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty())
}

/// Parses a decimal floating-point token with the standard library's correctly rounded parser
/// (so a value written with the shortest round-trip representation reads back bit for bit).
///
/// Accepts what [`str::parse`] accepts, including `nan` and `inf`: the callers reject
/// non-finite values with a message naming the line instead of calling them non-numeric.
pub(crate) fn parse_f64(token: &[u8]) -> Option<f64> {
    std::str::from_utf8(token).ok()?.parse().ok()
}

/// Parses a signed decimal integer token.
pub(crate) fn parse_i64(token: &[u8]) -> Option<i64> {
    std::str::from_utf8(token).ok()?.parse().ok()
}

/// True when the buffer holds nothing but whitespace (an "empty" file).
pub(crate) fn is_blank(bytes: &[u8]) -> bool {
    bytes.iter().all(u8::is_ascii_whitespace)
}
