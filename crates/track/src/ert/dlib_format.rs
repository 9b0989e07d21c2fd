//! Reader for dlib's serialisation of `dlib::shape_predictor` (the `.dat` files dlib ships and trains).
//!
//! The byte format, from dlib's headers (`dlib/serialize.h`, `dlib/float_details.h`,
//! `dlib/matrix/matrix.h`, `dlib/geometry/vector.h`, `dlib/image_processing/shape_predictor.h`):
//!
//! * **Integer** (any C++ integral type except `char`): one control byte, then `n` bytes of the absolute
//!   value, little endian. The control byte's low 4 bits are `n` (1..=sizeof(T); 0 is invalid, so zero is
//!   written as `01 00`), its high bit is the sign (signed types only).
//! * **Floating point**: a `float_details` pair — the mantissa (`int64`, signed) then the exponent
//!   (`int16`), both as integers above; the value is `ldexp((float)mantissa, exponent)`, with exponent
//!   32000/32001/32002 meaning +inf/−inf/NaN. (A first byte with any of the bits `0x70` set marks dlib's
//!   pre-2013 ASCII float format, which this reader rejects.)
//! * **`std::vector<T>`**: an `unsigned long` count, then the elements.
//! * **`matrix<float,0,1>`**: `long` rows, `long` columns (both negated in the newer format), then the
//!   elements row-major.
//! * **`dlib::vector<float,2>`**: x then y.
//! * **`shape_predictor`**: `int` version (= 1); `initial_shape` (column matrix of x0 y0 x1 y1 …, in the
//!   face box's normalised frame: box top-left corner = (0,0), bottom-right = (1,1));
//!   `forests: vector<vector<regression_tree>>` (per cascade level, per tree: `splits:
//!   vector<{idx1: ulong, idx2: ulong, thresh: float}>` in breadth-first order, then `leaf_values:
//!   vector<matrix<float,0,1>>`); `anchor_idx: vector<vector<ulong>>` and `deltas:
//!   vector<vector<vector<float,2>>>` (per cascade, per feature pixel: the nearest landmark of the initial
//!   shape and the offset from it).
//!
//! Everything is validated while reading; errors name the file, the byte offset and what was expected.

use std::path::Path;

use super::ErtError;

/// One split node: the feature pixel pair and the intensity-difference threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RawSplit {
    pub idx1: u64,
    pub idx2: u64,
    pub thresh: f32,
}

/// One regression tree as stored: splits breadth-first (its `splits + 1` leaves, `shape_len` floats
/// each, are appended to the parser's leaf vector in file order).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RawTree {
    pub splits: Vec<RawSplit>,
}

/// The predictor exactly as serialised (after validation).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RawPredictor {
    pub initial_shape: Vec<f32>,
    pub forests: Vec<Vec<RawTree>>,
    pub anchor_idx: Vec<Vec<u64>>,
    pub deltas: Vec<Vec<[f32; 2]>>,
}

/// Sizes beyond which a file is treated as corrupt rather than allocated for.
const MAX_PARTS: u64 = 10_000;
const MAX_CASCADES: u64 = 1_000;
const MAX_TREES: u64 = 100_000;
const MAX_SPLITS: u64 = (1 << 16) - 1;
pub(crate) const MAX_FEATURE_POOL: u64 = 4096;

/// Low-level failure of one primitive read, turned into an [`ErtError`] with context by the caller.
enum Fault {
    Truncated,
    BadControl(u8),
    Overflow,
    AsciiFloat,
}

struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    fn error(&self, at: usize, fault: Fault, what: &dyn Fn() -> String) -> ErtError {
        let detail = match fault {
            Fault::Truncated => format!("file ends at byte {} (truncated)", self.buf.len()),
            Fault::BadControl(b) => format!("invalid integer control byte 0x{b:02x}"),
            Fault::Overflow => "integer too large for its type".to_string(),
            Fault::AsciiFloat => {
                "old ASCII float encoding (pre-2013 dlib), not supported; re-save the model with a current dlib"
                    .to_string()
            }
        };
        ErtError::Format { path: self.path.to_path_buf(), offset: at as u64, expected: what(), found: detail }
    }

    /// Magnitude bytes of an integer: returns (negative flag, magnitude).
    #[inline(always)]
    fn raw_int(&mut self, max_bytes: u8, signed: bool) -> Result<(bool, u64), (usize, Fault)> {
        let start = self.pos;
        let Some(&ctrl) = self.buf.get(start) else {
            return Err((start, Fault::Truncated));
        };
        let (neg, n) = if signed {
            (ctrl & 0x80 != 0, ctrl & 0x0F)
        } else {
            // dlib masks the 3 reserved bits and keeps the sign bit, which then makes `n` too large.
            (false, ctrl & 0x8F)
        };
        if n == 0 || n > max_bytes {
            return Err((start, Fault::BadControl(ctrl)));
        }
        let end = start + 1 + n as usize;
        let Some(bytes) = self.buf.get(start + 1..end) else {
            return Err((start, Fault::Truncated));
        };
        let mut v = 0u64;
        for &b in bytes.iter().rev() {
            v = (v << 8) | b as u64;
        }
        self.pos = end;
        Ok((neg, v))
    }

    #[inline(always)]
    fn ulong(&mut self, what: &dyn Fn() -> String) -> Result<u64, ErtError> {
        self.raw_int(8, false).map(|(_, v)| v).map_err(|(at, f)| self.error(at, f, what))
    }

    /// A signed integer of `bytes` bytes (`int` = 4, `long` = 8, `int16` = 2).
    #[inline(always)]
    fn signed(&mut self, bytes: u8, what: &dyn Fn() -> String) -> Result<i64, ErtError> {
        let start = self.pos;
        let (neg, mag) = self.raw_int(bytes, true).map_err(|(at, f)| self.error(at, f, what))?;
        // Like dlib, the magnitude is read into the signed type; reject what would not fit.
        let limit = if bytes >= 8 { i64::MAX as u64 } else { (1u64 << (8 * bytes as u32 - 1)) - 1 };
        if mag > limit {
            return Err(self.error(start, Fault::Overflow, what));
        }
        Ok(if neg { -(mag as i64) } else { mag as i64 })
    }

    #[inline(always)]
    fn float(&mut self, what: &dyn Fn() -> String) -> Result<f32, ErtError> {
        let start = self.pos;
        match self.buf.get(start) {
            None => return Err(self.error(start, Fault::Truncated, what)),
            Some(&b) if b & 0x70 != 0 => return Err(self.error(start, Fault::AsciiFloat, what)),
            _ => {}
        }
        let mantissa = self.signed(8, what)?;
        let exponent = self.signed(2, what)?;
        Ok(match exponent {
            32000 => f32::INFINITY,
            32001 => f32::NEG_INFINITY,
            e if e > 32001 => f32::NAN,
            e => ldexp_f32(mantissa as f32, e as i32),
        })
    }

    /// A finite float (every number in a shape predictor must be finite).
    #[inline(always)]
    fn finite(&mut self, what: &dyn Fn() -> String) -> Result<f32, ErtError> {
        if let Some((v, next)) = fast_finite(self.buf, self.pos) {
            self.pos = next;
            return Ok(v);
        }
        let start = self.pos;
        let v = self.float(what)?;
        if !v.is_finite() {
            return Err(ErtError::Format {
                path: self.path.to_path_buf(),
                offset: start as u64,
                expected: what(),
                found: format!("non-finite value {v}"),
            });
        }
        Ok(v)
    }

    /// A count, checked against a sanity bound so a corrupt file cannot make us allocate terabytes.
    fn count(&mut self, max: u64, what: &dyn Fn() -> String) -> Result<usize, ErtError> {
        let start = self.pos;
        let n = self.ulong(what)?;
        if n > max {
            return Err(self.invalid(start, what, format!("{n}, more than the sane maximum {max}")));
        }
        Ok(n as usize)
    }

    /// Header of a `matrix<float,0,1>`: returns its length after checking it is a column.
    fn column_header(&mut self, what: &dyn Fn() -> String) -> Result<usize, ErtError> {
        let start = self.pos;
        let mut nr = self.signed(8, &|| format!("{} (row count)", what()))?;
        let mut nc = self.signed(8, &|| format!("{} (column count)", what()))?;
        if nr < 0 || nc < 0 {
            nr = -nr;
            nc = -nc;
        }
        if nc != 1 || nr < 0 {
            return Err(self.invalid(start, what, format!("a {nr}x{nc} matrix, not a column vector")));
        }
        Ok(nr as usize)
    }

    /// A capacity for `n` items of at least `min_bytes` each that the rest of the file could hold, so
    /// a corrupt count cannot trigger a huge allocation before the truncation is noticed.
    fn cap(&self, n: usize, min_bytes: usize) -> usize {
        n.min((self.buf.len() - self.pos) / min_bytes)
    }

    fn invalid(&self, at: usize, what: &dyn Fn() -> String, found: String) -> ErtError {
        ErtError::Format { path: self.path.to_path_buf(), offset: at as u64, expected: what(), found }
    }
}

/// `ldexp` for f32 as dlib does it (`std::ldexp((float)mantissa, exponent)`), exact including subnormals.
#[inline(always)]
fn ldexp_f32(m: f32, e: i32) -> f32 {
    // Scale in f64, exact (m has at most 24 significant bits and the product stays a normal f64), then
    // round once to f32 — what ldexpf does, also for subnormal and overflowing results.
    let m = m as f64;
    if (-1022..=1023).contains(&e) {
        return (m * f64::from_bits(((e + 1023) as u64) << 52)) as f32;
    }
    let mut v = m;
    let mut e = e.clamp(-2000, 2000);
    while e > 1000 {
        v *= 2f64.powi(1000);
        e -= 1000;
    }
    while e < -1000 {
        v *= 2f64.powi(-1000);
        e += 1000;
    }
    (v * 2f64.powi(e)) as f32
}

/// Fast path for a finite float at `pos` with at least 12 bytes left: `(value, next position)`, or
/// `None` for anything unusual (the checked path then decodes it or reports the error).
#[inline(always)]
fn fast_finite(buf: &[u8], pos: usize) -> Option<(f32, usize)> {
    let tail: &[u8; 12] = buf.get(pos..pos + 12)?.try_into().ok()?;
    let c = tail[0];
    let n = (c & 0x0F) as usize;
    if c & 0x70 != 0 || n == 0 || n > 8 {
        return None;
    }
    let raw = u64::from_le_bytes([tail[1], tail[2], tail[3], tail[4], tail[5], tail[6], tail[7], tail[8]]);
    let mag = if n == 8 { raw } else { raw & ((1u64 << (8 * n)) - 1) };
    if mag > i64::MAX as u64 {
        return None;
    }
    let c2 = tail[1 + n];
    let n2 = (c2 & 0x0F) as usize;
    if n2 == 0 || n2 > 2 {
        return None;
    }
    let e_mag = tail[2 + n] as i32 | if n2 == 2 { (tail[3 + n] as i32) << 8 } else { 0 };
    let e = if c2 & 0x80 != 0 { -e_mag } else { e_mag };
    if e >= 32000 {
        return None;
    }
    let m = if c & 0x80 != 0 { -(mag as i64) } else { mag as i64 };
    let v = ldexp_f32(m as f32, e);
    v.is_finite().then_some((v, pos + 2 + n + n2))
}

/// Parse a whole `shape_predictor` file image. Every leaf's values are appended to `leaves` in file
/// order (cascade, tree, leaf), so the caller chooses their storage.
pub(crate) fn parse(buf: &[u8], path: &Path, leaves: &mut Vec<f32>) -> Result<RawPredictor, ErtError> {
    let mut r = Reader { buf, pos: 0, path };

    let at = r.pos;
    let version = r.signed(4, &|| "the shape_predictor version (int)".into())?;
    if version != 1 {
        return Err(r.invalid(
            at,
            &|| "shape_predictor version 1 (a dlib shape predictor .dat file)".into(),
            format!("version {version}"),
        ));
    }

    let at = r.pos;
    let shape_len = r.column_header(&|| "initial_shape (matrix<float,0,1>)".into())?;
    if shape_len == 0 || shape_len & 1 != 0 || shape_len as u64 > 2 * MAX_PARTS {
        return Err(r.invalid(
            at,
            &|| "initial_shape with an even, positive number of coordinates".into(),
            format!("{shape_len} coordinates"),
        ));
    }
    let mut initial_shape = Vec::with_capacity(r.cap(shape_len, 4));
    for i in 0..shape_len {
        initial_shape.push(r.finite(&|| format!("initial_shape coordinate {i}"))?);
    }

    let n_cascades = r.count(MAX_CASCADES, &|| "the number of cascade levels".into())?;
    if n_cascades == 0 {
        return Err(r.invalid(r.pos, &|| "at least one cascade level".into(), "0".into()));
    }
    let mut forests = Vec::with_capacity(r.cap(n_cascades, 2));
    for c in 0..n_cascades {
        let n_trees = r.count(MAX_TREES, &|| format!("the number of trees in cascade {c}"))?;
        let mut trees = Vec::with_capacity(r.cap(n_trees, 4));
        for t in 0..n_trees {
            let at = r.pos;
            let n_splits =
                r.count(MAX_SPLITS, &|| format!("the number of splits of cascade {c} tree {t}"))?;
            let mut splits = Vec::with_capacity(r.cap(n_splits, 8));
            for s in 0..n_splits {
                let idx1 = r.ulong(&|| format!("cascade {c} tree {t} split {s} idx1"))?;
                let idx2 = r.ulong(&|| format!("cascade {c} tree {t} split {s} idx2"))?;
                let thresh = r.finite(&|| format!("cascade {c} tree {t} split {s} threshold"))?;
                splits.push(RawSplit { idx1, idx2, thresh });
            }
            let n_leaves =
                r.count(MAX_SPLITS + 1, &|| format!("the number of leaves of cascade {c} tree {t}"))?;
            if n_leaves != n_splits + 1 || !n_leaves.is_power_of_two() {
                return Err(r.invalid(
                    at,
                    &|| format!("cascade {c} tree {t}: a full binary tree (leaves = splits + 1 = 2^depth)"),
                    format!("{n_splits} splits and {n_leaves} leaves"),
                ));
            }
            for l in 0..n_leaves {
                let at = r.pos;
                let len =
                    r.column_header(&|| format!("cascade {c} tree {t} leaf {l} (matrix<float,0,1>)"))?;
                if len != shape_len {
                    return Err(r.invalid(
                        at,
                        &|| {
                            format!(
                                "cascade {c} tree {t} leaf {l} with {shape_len} values (one per coordinate)"
                            )
                        },
                        format!("{len} values"),
                    ));
                }
                for _ in 0..shape_len {
                    leaves.push(r.finite(&|| format!("cascade {c} tree {t} leaf {l} value"))?);
                }
            }
            trees.push(RawTree { splits });
        }
        forests.push(trees);
    }

    let n_parts = (shape_len / 2) as u64;
    let at = r.pos;
    let n = r.count(MAX_CASCADES, &|| "the number of anchor index lists".into())?;
    if n != n_cascades {
        return Err(r.invalid(
            at,
            &|| format!("{n_cascades} anchor index lists (one per cascade)"),
            n.to_string(),
        ));
    }
    let mut anchor_idx = Vec::with_capacity(r.cap(n, 2));
    for c in 0..n {
        let len = r.count(MAX_FEATURE_POOL, &|| format!("the feature pool size of cascade {c}"))?;
        let mut v = Vec::with_capacity(r.cap(len, 2));
        for i in 0..len {
            let at = r.pos;
            let a = r.ulong(&|| format!("cascade {c} feature pixel {i} anchor landmark"))?;
            if a >= n_parts {
                return Err(r.invalid(
                    at,
                    &|| format!("cascade {c} feature pixel {i} anchor landmark < {n_parts}"),
                    a.to_string(),
                ));
            }
            v.push(a);
        }
        anchor_idx.push(v);
    }

    let at = r.pos;
    let n = r.count(MAX_CASCADES, &|| "the number of pixel offset lists".into())?;
    if n != n_cascades {
        return Err(r.invalid(
            at,
            &|| format!("{n_cascades} pixel offset lists (one per cascade)"),
            n.to_string(),
        ));
    }
    let mut deltas = Vec::with_capacity(r.cap(n, 2));
    for (c, anchors) in anchor_idx.iter().enumerate() {
        let at = r.pos;
        let len = r.count(MAX_FEATURE_POOL, &|| format!("the number of pixel offsets of cascade {c}"))?;
        if len != anchors.len() {
            return Err(r.invalid(
                at,
                &|| format!("{} pixel offsets in cascade {c} (one per anchor)", anchors.len()),
                len.to_string(),
            ));
        }
        let mut v = Vec::with_capacity(r.cap(len, 8));
        for i in 0..len {
            let x = r.finite(&|| format!("cascade {c} feature pixel {i} offset x"))?;
            let y = r.finite(&|| format!("cascade {c} feature pixel {i} offset y"))?;
            v.push([x, y]);
        }
        deltas.push(v);
    }

    if r.pos != buf.len() {
        return Err(r.invalid(
            r.pos,
            &|| "end of file after the pixel offsets".into(),
            format!("{} trailing bytes", buf.len() - r.pos),
        ));
    }

    // Split indices refer to the cascade's feature pool, known only now.
    for (c, trees) in forests.iter().enumerate() {
        let pool = anchor_idx[c].len() as u64;
        for (t, tree) in trees.iter().enumerate() {
            for (s, sp) in tree.splits.iter().enumerate() {
                if sp.idx1 >= pool || sp.idx2 >= pool {
                    return Err(ErtError::Invalid {
                        path: path.to_path_buf(),
                        what: format!(
                            "cascade {c} tree {t} split {s} uses feature pixels {} and {}, but the cascade \
                             has only {pool}",
                            sp.idx1, sp.idx2
                        ),
                    });
                }
            }
        }
    }

    Ok(RawPredictor { initial_shape, forests, anchor_idx, deltas })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// dlib's `pack_int` for tests: the writer side of the integer format.
    pub(crate) fn put_int(out: &mut Vec<u8>, v: i64) {
        let neg = v < 0;
        let mut m = v.unsigned_abs();
        let mut bytes = Vec::new();
        loop {
            bytes.push((m & 0xFF) as u8);
            m >>= 8;
            if m == 0 {
                break;
            }
        }
        out.push(bytes.len() as u8 | if neg { 0x80 } else { 0 });
        out.extend_from_slice(&bytes);
    }

    /// dlib's `float_details` conversion for tests: mantissa/exponent, low zero bytes shifted off.
    pub(crate) fn put_float(out: &mut Vec<u8>, v: f32) {
        let (mut mant, mut exp) = if v == 0.0 {
            (0i64, 0i64)
        } else {
            // frexp: v = f * 2^e with 0.5 <= |f| < 1; mantissa = f * 2^24, exponent = e - 24.
            let bits = v.to_bits();
            let raw_exp = ((bits >> 23) & 0xFF) as i64;
            let frac = (bits & 0x7F_FFFF) as i64;
            let (m, e) = if raw_exp == 0 { (frac, -149) } else { (frac | 0x80_0000, raw_exp - 150) };
            // Normalise to 24 significant bits like frexp * 2^24.
            let mut m = m;
            let mut e = e;
            while m < 0x80_0000 {
                m <<= 1;
                e -= 1;
            }
            (if v < 0.0 { -m } else { m }, e)
        };
        for _ in 0..8 {
            if mant & 0xFF != 0 {
                break;
            }
            mant >>= 8;
            exp += 8;
        }
        if v == 0.0 {
            mant = 0;
            exp = 0;
        }
        put_int(out, mant);
        put_int(out, exp);
    }

    fn read_float(bytes: &[u8]) -> Result<f32, ErtError> {
        let mut r = Reader { buf: bytes, pos: 0, path: Path::new("mem") };
        r.float(&|| "a float".into())
    }

    #[test]
    fn integers_round_trip_dlib_encoding() {
        for v in [0i64, 1, 255, 256, 65535, 1 << 40, -1, -300, i64::MAX, -i64::MAX] {
            let mut b = Vec::new();
            put_int(&mut b, v);
            let mut r = Reader { buf: &b, pos: 0, path: Path::new("mem") };
            assert_eq!(r.signed(8, &|| "x".into()).ok(), Some(v), "value {v}");
            assert_eq!(r.pos, b.len());
        }
        // Zero is `01 00`, and a zero-length control byte is an error (as in dlib).
        let mut b = Vec::new();
        put_int(&mut b, 0);
        assert_eq!(b, [1, 0]);
        let mut r = Reader { buf: &[0u8, 0], pos: 0, path: Path::new("mem") };
        assert!(r.ulong(&|| "x".into()).is_err());
    }

    #[test]
    fn unsigned_rejects_sign_bit_and_oversize() {
        let mut r = Reader { buf: &[0x81, 5], pos: 0, path: Path::new("mem") };
        assert!(r.ulong(&|| "x".into()).is_err());
        let mut r = Reader { buf: &[0x09, 0, 0, 0, 0, 0, 0, 0, 0, 0], pos: 0, path: Path::new("mem") };
        assert!(r.ulong(&|| "x".into()).is_err());
        // An `int` cannot hold 5 bytes.
        let mut r = Reader { buf: &[0x05, 1, 1, 1, 1, 1], pos: 0, path: Path::new("mem") };
        assert!(r.signed(4, &|| "x".into()).is_err());
    }

    #[test]
    fn floats_round_trip_dlib_encoding() {
        for v in [0.0f32, 1.0, -1.0, 0.5, 0.1, -123.456, 1e-30, 3.4e38, f32::MIN_POSITIVE, 1e-45] {
            let mut b = Vec::new();
            put_float(&mut b, v);
            assert_eq!(read_float(&b).unwrap().to_bits(), v.to_bits(), "value {v}");
        }
        // 1.0 is mantissa 0x80 (after shifting off two zero bytes), exponent -7.
        let mut b = Vec::new();
        put_float(&mut b, 1.0);
        assert_eq!(b, [0x01, 0x80, 0x81, 0x07]);
        // Special exponents.
        let mut b = Vec::new();
        put_int(&mut b, 0);
        put_int(&mut b, 32000);
        assert_eq!(read_float(&b).unwrap(), f32::INFINITY);
    }

    #[test]
    fn fast_float_path_agrees_with_checked_path() {
        let mut state = 0x1234_5678_9abc_def0u64;
        for _ in 0..20_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let v = f32::from_bits(state as u32);
            if !v.is_finite() {
                continue;
            }
            let mut b = Vec::new();
            put_float(&mut b, v);
            let len = b.len();
            b.extend_from_slice(&[0; 12]);
            let (fast, next) = fast_finite(&b, 0).expect("fast path");
            assert_eq!((fast.to_bits(), next), (v.to_bits(), len), "value {v:e}");
            assert_eq!(read_float(&b).unwrap().to_bits(), v.to_bits());
        }
    }

    #[test]
    fn ascii_floats_and_truncation_are_clear_errors() {
        let e = read_float(b"1.5 ").unwrap_err().to_string();
        assert!(e.contains("ASCII"), "{e}");
        let e = read_float(&[0x02, 0x80]).unwrap_err().to_string();
        assert!(e.contains("truncated") && e.contains("a float"), "{e}");
    }
}
