//! PCL point clouds (`.pcd`, format v0.7) as PCL's `PCDReader` reads them: a text header
//! (`VERSION`, `FIELDS`, `SIZE`, `TYPE`, `COUNT`, `WIDTH`, `HEIGHT`, `VIEWPOINT`,
//! `POINTS`, `DATA`), then the points as `ascii` (one line each), `binary` (packed
//! records) or `binary_compressed` (two little-endian `u32`s, the compressed and the
//! uncompressed size, then LZF data holding the fields one after the other: all `x`, all
//! `y`, …). Colour is PCL's packed `rgb` (a float whose bits are `0x00RRGGBB`) or `rgba`
//! (`u32` `0xAARRGGBB`); missing points are NaN.
//!
//! Every header field is checked against the others and against the data before anything
//! large is allocated: a hostile file gets an error naming what is wrong.

use std::path::Path;

use super::SceneError;

/// The most points a cloud may declare (a 16k × 16k organised cloud): far above any
/// depth sensor, and the allocation is checked against the decode budget as well.
pub const MAX_POINTS: u64 = 1 << 28;

/// The longest header (bytes) before `DATA`.
const MAX_HEADER: usize = 64 << 10;

/// A PCD file's points, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCloud {
    pub width: usize,
    pub height: usize,
    /// Row-major points, metres; `[NaN; 3]` where the sensor saw nothing.
    pub points: Vec<[f32; 3]>,
    /// Per-point colour, when the file has `rgb` or `rgba`.
    pub colors: Option<Vec<[u8; 3]>>,
    /// The names of the fields, in file order.
    pub fields: Vec<String>,
    /// Every other scalar field's values as `f64` (`label`, `intensity`, …), by name.
    extra: Vec<(String, Vec<f64>)>,
}

impl PointCloud {
    /// Whether the cloud is organised (an image of points, `HEIGHT` > 1).
    pub fn is_organised(&self) -> bool {
        self.height > 1
    }

    /// The values of scalar field `name` (not x, y, z, rgb, rgba), if the file has it.
    pub fn field(&self, name: &str) -> Option<&[f64]> {
        self.extra
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}

/// The type of one field's values.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    I8,
    I16,
    I32,
    I64,
    U8,
    U16,
    U32,
    U64,
    F32,
    F64,
}

impl Kind {
    fn of(ty: &str, size: usize) -> Option<Kind> {
        Some(match (ty, size) {
            ("I", 1) => Kind::I8,
            ("I", 2) => Kind::I16,
            ("I", 4) => Kind::I32,
            ("I", 8) => Kind::I64,
            ("U", 1) => Kind::U8,
            ("U", 2) => Kind::U16,
            ("U", 4) => Kind::U32,
            ("U", 8) => Kind::U64,
            ("F", 4) => Kind::F32,
            ("F", 8) => Kind::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Kind::I8 | Kind::U8 => 1,
            Kind::I16 | Kind::U16 => 2,
            Kind::I32 | Kind::U32 | Kind::F32 => 4,
            Kind::I64 | Kind::U64 | Kind::F64 => 8,
        }
    }

    /// The value of little-endian `b` (exactly `size` bytes).
    fn read(self, b: &[u8]) -> f64 {
        let a = |n: usize| -> [u8; 8] {
            let mut out = [0u8; 8];
            out[..n].copy_from_slice(&b[..n]);
            out
        };
        match self {
            Kind::I8 => b[0] as i8 as f64,
            Kind::U8 => b[0] as f64,
            Kind::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Kind::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Kind::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Kind::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Kind::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Kind::I64 => i64::from_le_bytes(a(8)) as f64,
            Kind::U64 => u64::from_le_bytes(a(8)) as f64,
            Kind::F64 => f64::from_le_bytes(a(8)),
        }
    }

    /// The raw bits of a 4-byte value (packed colours).
    fn bits(self, b: &[u8]) -> Option<u32> {
        (self.size() == 4).then(|| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// Parses one ASCII value: its number, and for 4-byte values its bits as the binary
    /// formats hold them (PCL writes a packed `rgb` float in ASCII as its value).
    fn parse(self, s: &str) -> Option<(f64, u32)> {
        match self {
            Kind::F32 => {
                let v: f32 = s.parse().ok()?;
                Some((v as f64, v.to_bits()))
            }
            Kind::F64 => s.parse::<f64>().ok().map(|v| (v, 0)),
            Kind::I8 | Kind::I16 | Kind::I32 | Kind::I64 => {
                let v: i64 = s.parse().ok()?;
                Some((v as f64, v as u32))
            }
            Kind::U8 | Kind::U16 | Kind::U32 | Kind::U64 => {
                let v: u64 = s.parse().ok()?;
                Some((v as f64, v as u32))
            }
        }
    }
}

/// One field of the header.
#[derive(Clone, Debug)]
struct Field {
    name: String,
    kind: Kind,
    count: usize,
}

/// The parsed header.
#[derive(Clone, Debug)]
struct Header {
    fields: Vec<Field>,
    width: usize,
    height: usize,
    points: usize,
    data: String,
}

impl Header {
    /// Bytes per point.
    fn point_size(&self) -> usize {
        self.fields.iter().map(|f| f.kind.size() * f.count).sum()
    }
}

/// Reads a PCD file.
pub fn read_pcd(path: &Path) -> Result<PointCloud, SceneError> {
    let bytes = std::fs::read(path).map_err(|e| SceneError::io(path, e))?;
    parse_pcd(path, &bytes)
}

/// Parses the bytes of a PCD file (`path` names it in errors).
pub fn parse_pcd(path: &Path, bytes: &[u8]) -> Result<PointCloud, SceneError> {
    let bad = |why: String| SceneError::format(path, why);
    let (header, body) = parse_header(path, bytes)?;
    let point_size = header.point_size();
    let n = header.points;
    let values = header.fields.iter().map(|f| f.count).sum::<usize>();
    // What decoding allocates: every value as f64, points and colours.
    let need = (n as u64).saturating_mul(values as u64 * 8 + 16);
    super::limits::check_decode(path, need, &format!("a cloud of {n} points"))?;
    // Per field: the raw bytes of every point's values, field-major (as the compressed
    // layout holds them), so the three data layouts end in one decoder below.
    let mut columns: Vec<Vec<u8>> = header
        .fields
        .iter()
        .map(|f| Vec::with_capacity(n * f.kind.size() * f.count))
        .collect();
    match header.data.as_str() {
        "binary" => {
            let need = n
                .checked_mul(point_size)
                .ok_or_else(|| bad("the declared size overflows".into()))?;
            if body.len() < need {
                return Err(bad(format!(
                    "DATA binary holds {} bytes; {n} points of {point_size} bytes need {need} \
                     (the file is truncated)",
                    body.len()
                )));
            }
            for rec in body[..need].chunks_exact(point_size.max(1)) {
                let mut o = 0;
                for (f, col) in header.fields.iter().zip(columns.iter_mut()) {
                    let len = f.kind.size() * f.count;
                    col.extend_from_slice(&rec[o..o + len]);
                    o += len;
                }
            }
        }
        "binary_compressed" => compressed_columns(path, &header, body, &mut columns)?,
        "ascii" => ascii_columns(path, &header, body, &mut columns)?,
        other => {
            return Err(bad(format!(
                "DATA {other:?}: expected ascii, binary or binary_compressed"
            )));
        }
    }
    decode(header, columns)
}

/// The columns of a `DATA binary_compressed` body: LZF, field-major.
fn compressed_columns(
    path: &Path,
    header: &Header,
    body: &[u8],
    columns: &mut [Vec<u8>],
) -> Result<(), SceneError> {
    let bad = |why: String| SceneError::format(path, why);
    let (n, point_size) = (header.points, header.point_size());
    if body.len() < 8 {
        return Err(bad(
            "DATA binary_compressed: the two size words are missing".into(),
        ));
    }
    let compressed = u32::from_le_bytes([body[0], body[1], body[2], body[3]]) as usize;
    let raw = u32::from_le_bytes([body[4], body[5], body[6], body[7]]) as usize;
    let expected = n
        .checked_mul(point_size)
        .ok_or_else(|| bad("the declared size overflows".into()))?;
    if raw != expected {
        return Err(bad(format!(
            "DATA binary_compressed declares {raw} uncompressed bytes; {n} points of \
             {point_size} bytes are {expected}"
        )));
    }
    if body.len() - 8 < compressed {
        return Err(bad(format!(
            "DATA binary_compressed declares {compressed} compressed bytes; the file \
             holds {} (truncated)",
            body.len() - 8
        )));
    }
    let data = if raw == 0 {
        Vec::new()
    } else {
        lzf::decompress(&body[8..8 + compressed], raw)
            .map_err(|e| bad(format!("DATA binary_compressed: bad LZF data ({e:?})")))?
    };
    if data.len() != raw {
        return Err(bad(format!(
            "DATA binary_compressed: {} bytes decompressed, {raw} declared",
            data.len()
        )));
    }
    let mut o = 0;
    for (f, col) in header.fields.iter().zip(columns.iter_mut()) {
        let len = n * f.kind.size() * f.count;
        col.extend_from_slice(&data[o..o + len]);
        o += len;
    }
    Ok(())
}

/// The columns of a `DATA ascii` body: one point per line, values as the fields declare.
fn ascii_columns(
    path: &Path,
    header: &Header,
    body: &[u8],
    columns: &mut [Vec<u8>],
) -> Result<(), SceneError> {
    let bad = |why: String| SceneError::format(path, why);
    let n = header.points;
    let text = std::str::from_utf8(body)
        .map_err(|_| bad("DATA ascii holds bytes that are not text".into()))?;
    let mut rows = 0usize;
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if rows == n {
            return Err(bad(format!(
                "DATA ascii holds more than the {n} points declared"
            )));
        }
        let mut words = line.split_ascii_whitespace();
        for (f, col) in header.fields.iter().zip(columns.iter_mut()) {
            for _ in 0..f.count {
                let w = words.next().ok_or_else(|| {
                    bad(format!(
                        "point {rows}: fewer values than the fields declare"
                    ))
                })?;
                let (v, bits) = ascii_value(f, w).ok_or_else(|| {
                    bad(format!(
                        "point {rows}: {w:?} is not a value of field {}",
                        f.name
                    ))
                })?;
                push_value(col, f.kind, v, bits);
            }
        }
        if words.next().is_some() {
            return Err(bad(format!(
                "point {rows}: more values than the fields declare"
            )));
        }
        rows += 1;
    }
    if rows != n {
        return Err(bad(format!(
            "DATA ascii holds {rows} points; POINTS declares {n}"
        )));
    }
    Ok(())
}

/// An ASCII value: `nan` for a float, or a number of the field's type.
fn ascii_value(f: &Field, w: &str) -> Option<(f64, u32)> {
    if matches!(f.kind, Kind::F32 | Kind::F64) && w.eq_ignore_ascii_case("nan") {
        return Some((f64::NAN, f32::NAN.to_bits()));
    }
    f.kind.parse(w)
}

/// Appends one value in the little-endian layout of `kind`.
fn push_value(col: &mut Vec<u8>, kind: Kind, v: f64, bits: u32) {
    match kind {
        Kind::F32 => col.extend_from_slice(&(v as f32).to_le_bytes()),
        Kind::F64 => col.extend_from_slice(&v.to_le_bytes()),
        Kind::I8 | Kind::U8 => col.push(bits as u8),
        Kind::I16 | Kind::U16 => col.extend_from_slice(&(bits as u16).to_le_bytes()),
        Kind::I32 | Kind::U32 => col.extend_from_slice(&bits.to_le_bytes()),
        Kind::I64 => col.extend_from_slice(&(v as i64).to_le_bytes()),
        Kind::U64 => col.extend_from_slice(&(v as u64).to_le_bytes()),
    }
}

/// The fields the FIELDS, SIZE, TYPE and COUNT lines declare (COUNT 1 where absent),
/// each a PCD type, named once, with x, y and z single floats.
fn fields_of(
    path: &Path,
    names: Option<Vec<String>>,
    sizes: Option<Vec<usize>>,
    types: Option<Vec<String>>,
    counts: Option<Vec<usize>>,
) -> Result<Vec<Field>, SceneError> {
    let bad = |why: String| SceneError::format(path, why);
    let names = names.ok_or_else(|| bad("no FIELDS line".into()))?;
    if names.is_empty() {
        return Err(bad("FIELDS names no field".into()));
    }
    let sizes = sizes.ok_or_else(|| bad("no SIZE line".into()))?;
    let types = types.ok_or_else(|| bad("no TYPE line".into()))?;
    let counts = counts.unwrap_or_else(|| vec![1; names.len()]);
    if sizes.len() != names.len() || types.len() != names.len() || counts.len() != names.len() {
        return Err(bad(format!(
            "FIELDS names {} fields but SIZE has {}, TYPE {} and COUNT {}",
            names.len(),
            sizes.len(),
            types.len(),
            counts.len()
        )));
    }
    let mut fields = Vec::with_capacity(names.len());
    for (((name, size), ty), count) in names.iter().zip(&sizes).zip(&types).zip(&counts) {
        let kind = Kind::of(ty, *size).ok_or_else(|| {
            bad(format!(
                "field {name}: TYPE {ty} with SIZE {size} is not a PCD type"
            ))
        })?;
        if fields
            .iter()
            .any(|f: &Field| f.name == *name && name != "_")
        {
            return Err(bad(format!("field {name} is named twice")));
        }
        fields.push(Field {
            name: name.clone(),
            kind,
            count: *count,
        });
    }
    for axis in ["x", "y", "z"] {
        match fields.iter().find(|f| f.name == axis) {
            None => {
                return Err(bad(format!(
                    "no field {axis}: a point cloud needs x, y and z"
                )));
            }
            Some(f) if f.count != 1 || !matches!(f.kind, Kind::F32 | Kind::F64) => {
                return Err(bad(format!("field {axis} must be one float (F 4 or F 8)")));
            }
            Some(_) => {}
        }
    }
    Ok(fields)
}

/// The header and the bytes after its `DATA` line.
fn parse_header<'a>(path: &Path, bytes: &'a [u8]) -> Result<(Header, &'a [u8]), SceneError> {
    let bad = |why: String| SceneError::format(path, why);
    let mut pos = 0usize;
    let mut names: Option<Vec<String>> = None;
    let mut sizes: Option<Vec<usize>> = None;
    let mut types: Option<Vec<String>> = None;
    let mut counts: Option<Vec<usize>> = None;
    let (mut width, mut height, mut points) = (None, None, None);
    loop {
        if pos >= bytes.len() {
            return Err(bad(
                "the header ends without a DATA line: not a PCD file".into()
            ));
        }
        if pos > MAX_HEADER {
            return Err(bad(format!(
                "no DATA line in the first {} KiB: not a PCD file",
                MAX_HEADER >> 10
            )));
        }
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |e| pos + e);
        let line = std::str::from_utf8(&bytes[pos..end])
            .map_err(|_| bad("the header is not text: not a PCD file".into()))?
            .trim();
        pos = (end + 1).min(bytes.len());
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut words = line.split_ascii_whitespace();
        let key = words.next().unwrap_or("").to_ascii_uppercase();
        let rest: Vec<&str> = words.collect();
        let number = |what: &str| -> Result<usize, SceneError> {
            match rest.as_slice() {
                [v] => v
                    .parse::<u64>()
                    .ok()
                    .filter(|&v| v <= MAX_POINTS)
                    .map(|v| v as usize)
                    .ok_or_else(|| {
                        bad(format!("{what} {v:?}: expected a count up to {MAX_POINTS}"))
                    }),
                _ => Err(bad(format!("{what}: expected one number"))),
            }
        };
        let list = |what: &str| -> Result<Vec<usize>, SceneError> {
            rest.iter()
                .map(|v| {
                    v.parse::<usize>()
                        .ok()
                        .filter(|&v| v > 0 && v <= 1 << 20)
                        .ok_or_else(|| bad(format!("{what} {v:?}: expected a positive number")))
                })
                .collect()
        };
        match key.as_str() {
            "VERSION" => {
                if !matches!(
                    rest.as_slice(),
                    ["0.7" | ".7" | "0.6" | ".6" | "0.5" | ".5"]
                ) {
                    return Err(bad(format!(
                        "VERSION {}: this reader takes PCD 0.5 to 0.7",
                        rest.join(" ")
                    )));
                }
            }
            "FIELDS" | "COLUMNS" => names = Some(rest.iter().map(|s| s.to_string()).collect()),
            "SIZE" => sizes = Some(list("SIZE")?),
            "TYPE" => types = Some(rest.iter().map(|s| s.to_ascii_uppercase()).collect()),
            "COUNT" => counts = Some(list("COUNT")?),
            "WIDTH" => width = Some(number("WIDTH")?),
            "HEIGHT" => height = Some(number("HEIGHT")?),
            "POINTS" => points = Some(number("POINTS")?),
            "VIEWPOINT" => {
                if rest.len() != 7 || rest.iter().any(|v| v.parse::<f64>().is_err()) {
                    return Err(bad("VIEWPOINT: expected 7 numbers".into()));
                }
            }
            "DATA" => {
                let data = match rest.as_slice() {
                    [d] => d.to_ascii_lowercase(),
                    _ => return Err(bad("DATA: expected one word".into())),
                };
                let fields = fields_of(path, names, sizes, types, counts)?;
                let width = width.ok_or_else(|| bad("no WIDTH line".into()))?;
                let height = height.unwrap_or(1);
                let points = points.unwrap_or(width.saturating_mul(height));
                if width as u64 * height as u64 != points as u64 {
                    return Err(bad(format!(
                        "WIDTH {width} × HEIGHT {height} is not POINTS {points}"
                    )));
                }
                return Ok((
                    Header {
                        fields,
                        width,
                        height,
                        points,
                        data,
                    },
                    &bytes[pos..],
                ));
            }
            other => {
                return Err(bad(format!(
                    "unknown header line {other:?}: not a PCD file"
                )));
            }
        }
    }
}

/// The cloud from the field-major columns.
fn decode(header: Header, columns: Vec<Vec<u8>>) -> Result<PointCloud, SceneError> {
    let n = header.points;
    let column = |name: &str| {
        header
            .fields
            .iter()
            .position(|f| f.name == name)
            .map(|k| (&header.fields[k], &columns[k]))
    };
    let coord = |name: &str| -> Vec<f32> {
        let Some((f, col)) = column(name) else {
            return vec![f32::NAN; n];
        };
        let s = f.kind.size();
        col.chunks_exact(s).map(|b| f.kind.read(b) as f32).collect()
    };
    let (xs, ys, zs) = (coord("x"), coord("y"), coord("z"));
    let points: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let p = [xs[i], ys[i], zs[i]];
            if p.iter().all(|c| c.is_finite()) {
                p
            } else {
                [f32::NAN; 3]
            }
        })
        .collect();
    let colors = ["rgb", "rgba"].iter().find_map(|&name| {
        let (f, col) = column(name)?;
        let s = f.kind.size();
        if f.count != 1 || s != 4 {
            return None;
        }
        Some(
            col.chunks_exact(4)
                .map(|b| {
                    let v = f.kind.bits(b).unwrap_or(0);
                    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
                })
                .collect(),
        )
    });
    let extra = header
        .fields
        .iter()
        .zip(&columns)
        .filter(|(f, _)| {
            f.count == 1 && !matches!(f.name.as_str(), "x" | "y" | "z" | "rgb" | "rgba" | "_")
        })
        .map(|(f, col)| {
            let s = f.kind.size();
            (
                f.name.clone(),
                col.chunks_exact(s).map(|b| f.kind.read(b)).collect(),
            )
        })
        .collect();
    Ok(PointCloud {
        width: header.width,
        height: header.height,
        points,
        colors,
        fields: header.fields.iter().map(|f| f.name.clone()).collect(),
        extra,
    })
}

/// Pinhole intrinsics of an organised cloud, recovered from its points: per axis the
/// least-squares line through (x/z, u + ½) and (y/z, v + ½) over the valid points
/// (this project's half-integer pixel centres). `None` when fewer than 100 points are
/// valid or the fit leaves pixels more than half a pixel off (not a pinhole image).
pub fn recover_intrinsics(cloud: &PointCloud) -> Option<super::Intrinsics> {
    let (w, h) = (cloud.width, cloud.height);
    let mut sx = [0f64; 5];
    let mut sy = [0f64; 5];
    let mut count = 0usize;
    for (i, p) in cloud.points.iter().enumerate() {
        if !(p[2].is_finite() && p[2] > 1e-6) {
            continue;
        }
        let (a, b) = ((p[0] / p[2]) as f64, (p[1] / p[2]) as f64);
        let (u, v) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
        for (s, t, q) in [(&mut sx, a, u), (&mut sy, b, v)] {
            s[0] += t;
            s[1] += t * t;
            s[2] += q;
            s[3] += t * q;
            s[4] += q * q;
        }
        count += 1;
    }
    if count < 100 {
        return None;
    }
    let nf = count as f64;
    let fit = |s: &[f64; 5]| -> Option<(f64, f64, f64)> {
        let var = s[1] - s[0] * s[0] / nf;
        if var <= 1e-12 {
            return None;
        }
        let slope = (s[3] - s[0] * s[2] / nf) / var;
        let off = (s[2] - slope * s[0]) / nf;
        // Residual variance of the fit.
        let res = (s[4] - 2.0 * slope * s[3] - 2.0 * off * s[2]
            + slope * slope * s[1]
            + 2.0 * slope * off * s[0]
            + off * off * nf)
            / nf;
        Some((slope, off, res.max(0.0).sqrt()))
    };
    let (fx, cx, rx) = fit(&sx)?;
    let (fy, cy, ry) = fit(&sy)?;
    if rx > 0.5 || ry > 0.5 || fx <= 0.0 || fy <= 0.0 {
        return None;
    }
    Some(super::Intrinsics {
        fx: fx as f32,
        fy: fy as f32,
        cx: cx as f32,
        cy: cy as f32,
        width: w as u32,
        height: h as u32,
    })
}

/// The integer values of field `name` as label ids (0 unlabelled), each a whole number
/// within 0..=65535.
pub fn label_ids(cloud: &PointCloud, name: &str, path: &Path) -> Result<Vec<u16>, SceneError> {
    let values = cloud.field(name).ok_or_else(|| {
        SceneError::format(
            path,
            format!(
                "no scalar field {name:?} (fields: {})",
                cloud.fields.join(" ")
            ),
        )
    })?;
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            if v.fract() == 0.0 && (0.0..=65535.0).contains(&v) {
                Ok(v as u16)
            } else {
                Err(SceneError::format(
                    path,
                    format!(
                        "field {name} at point {i} is {v}; labels must be whole numbers within \
                         0..=65535"
                    ),
                ))
            }
        })
        .collect()
}

/// Writes an organised cloud as a scene folder: `image.png` (its colours, or grey from
/// depth), `points.exr` (missing points +inf), `mask.png`, `labels.png` when `labels`
/// are given (16-bit ids), and `scene.json` with the intrinsics. `dir` must exist.
pub fn write_scene_folder(
    cloud: &PointCloud,
    intrinsics: &super::Intrinsics,
    labels: Option<&[u16]>,
    name: Option<String>,
    dir: &Path,
) -> Result<(), SceneError> {
    use super::manifest::{LabelSource, MANIFEST_FORMAT, MANIFEST_VERSION, Manifest};
    let (w, h) = (cloud.width, cloud.height);
    let rgb: Vec<u8> = match &cloud.colors {
        Some(c) => c.iter().flatten().copied().collect(),
        None => cloud
            .points
            .iter()
            .flat_map(|p| {
                let g = if p[2].is_finite() {
                    (255.0 - (p[2] * 60.0).clamp(0.0, 230.0)) as u8
                } else {
                    0
                };
                [g, g, g]
            })
            .collect(),
    };
    crate::files::write_png(
        &dir.join("image.png"),
        w as u32,
        h as u32,
        image::ExtendedColorType::Rgb8,
        &rgb,
    )?;
    let points: Vec<[f32; 3]> = cloud
        .points
        .iter()
        .map(|p| {
            if p[2].is_finite() {
                *p
            } else {
                [f32::INFINITY; 3]
            }
        })
        .collect();
    super::exr_io::write_points_exr(&dir.join("points.exr"), w, h, &points)?;
    let mask: Vec<u8> = points
        .iter()
        .map(|p| if p[2].is_finite() { 255 } else { 0 })
        .collect();
    crate::files::write_png(
        &dir.join("mask.png"),
        w as u32,
        h as u32,
        image::ExtendedColorType::L8,
        &mask,
    )?;
    let mut label_source = LabelSource::default();
    if let Some(ids) = labels {
        super::masks::write_id_png(&dir.join("labels.png"), w, h, ids)?;
        label_source.map = Some("labels.png".into());
    }
    Manifest {
        format: MANIFEST_FORMAT.into(),
        version: MANIFEST_VERSION,
        name,
        image: "image.png".into(),
        points: Some("points.exr".into()),
        rgbd: None,
        mask: Some("mask.png".into()),
        fov: None,
        intrinsics: Some(*intrinsics),
        labels: label_source,
        up: None,
        annotation: "annotation.json".into(),
        point_cloud: None,
    }
    .save(&dir.join(super::manifest::MANIFEST_FILE))
}

fn sample_header(data: &str, fields: &str, size: &str, ty: &str, w: usize, h: usize) -> String {
    format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {fields}\nSIZE \
         {size}\nTYPE {ty}\nCOUNT {}\nWIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\n\
         POINTS {}\nDATA {data}\n",
        vec!["1"; fields.split(' ').count()].join(" "),
        w * h
    )
}

/// A 4×3 organised cloud of a plane at z = 2 seen through fx = fy = 10, cx = 2,
/// cy = 1.5 (half-integer centres), one point missing, with `rgba` and `label`, as the
/// three encodings (`ascii`, `binary`, `binary_compressed`): the fuzz seeds and the
/// tests' files.
pub fn sample_files() -> Vec<(String, Vec<u8>)> {
    let (w, h) = (4usize, 3usize);
    let mut pts = Vec::new();
    for v in 0..h {
        for u in 0..w {
            let z = 2.0f32;
            let x = ((u as f32 + 0.5) - 2.0) / 10.0 * z;
            let y = ((v as f32 + 0.5) - 1.5) / 10.0 * z;
            let rgba: u32 = 0xff00_0000 | ((u as u32 * 60) << 16) | ((v as u32 * 80) << 8) | 7;
            let label = (v * w + u) as u32 % 3;
            if (u, v) == (1, 1) {
                pts.push((f32::NAN, f32::NAN, f32::NAN, rgba, label));
            } else {
                pts.push((x, y, z, rgba, label));
            }
        }
    }
    let fields = "x y z rgba label";
    let mut out = Vec::new();
    let mut ascii = sample_header("ascii", fields, "4 4 4 4 4", "F F F U U", w, h).into_bytes();
    for p in &pts {
        let f = |v: f32| {
            if v.is_nan() {
                "nan".to_string()
            } else {
                v.to_string()
            }
        };
        ascii.extend(format!("{} {} {} {} {}\n", f(p.0), f(p.1), f(p.2), p.3, p.4).bytes());
    }
    out.push(("ascii".to_string(), ascii));
    let mut bin = sample_header("binary", fields, "4 4 4 4 4", "F F F U U", w, h).into_bytes();
    for p in &pts {
        for v in [p.0.to_bits(), p.1.to_bits(), p.2.to_bits(), p.3, p.4] {
            bin.extend(v.to_le_bytes());
        }
    }
    out.push(("binary".to_string(), bin));
    let mut soa = Vec::new();
    for k in 0..5 {
        for p in &pts {
            let v = [p.0.to_bits(), p.1.to_bits(), p.2.to_bits(), p.3, p.4][k];
            soa.extend(v.to_le_bytes());
        }
    }
    let packed = lzf::compress(&soa).unwrap_or_else(|_| soa.clone());
    let mut comp =
        sample_header("binary_compressed", fields, "4 4 4 4 4", "F F F U U", w, h).into_bytes();
    comp.extend((packed.len() as u32).to_le_bytes());
    comp.extend((soa.len() as u32).to_le_bytes());
    comp.extend(&packed);
    out.push(("binary_compressed".to_string(), comp));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_encodings_read_the_same_cloud() {
        let mut first: Option<PointCloud> = None;
        for (name, bytes) in sample_files() {
            let c = parse_pcd(Path::new(&name), &bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!((c.width, c.height), (4, 3), "{name}");
            assert!(c.points[5][0].is_nan(), "{name}: the missing point");
            assert_eq!(c.colors.as_ref().expect("rgba")[2], [120, 0, 7], "{name}");
            assert_eq!(c.field("label").expect("label")[4], 1.0, "{name}");
            let k = recover_intrinsics(&c).map(|k| (k.fx, k.cx, k.cy));
            // Too few points for the intrinsics fit.
            assert!(k.is_none());
            match &first {
                None => first = Some(c),
                Some(f) => {
                    assert_eq!(f.colors, c.colors, "{name}");
                    assert_eq!(f.field("label"), c.field("label"), "{name}");
                    for (a, b) in f.points.iter().zip(&c.points) {
                        assert!(a[0].is_nan() && b[0].is_nan() || a == b, "{name}");
                    }
                }
            }
        }
    }

    #[test]
    fn intrinsics_come_back_from_an_organised_cloud() {
        let (w, h) = (64usize, 48usize);
        let points = (0..w * h)
            .map(|i| {
                let (u, v) = ((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
                let z = 1.0 + 0.01 * (i % 7) as f32;
                [(u - 32.0) / 50.0 * z, (v - 24.0) / 50.0 * z, z]
            })
            .collect();
        let c = PointCloud {
            width: w,
            height: h,
            points,
            colors: None,
            fields: vec![],
            extra: vec![],
        };
        let k = recover_intrinsics(&c).expect("fit");
        assert!(
            (k.fx - 50.0).abs() < 1e-2 && (k.fy - 50.0).abs() < 1e-2,
            "{k:?}"
        );
        assert!(
            (k.cx - 32.0).abs() < 1e-2 && (k.cy - 24.0).abs() < 1e-2,
            "{k:?}"
        );
    }

    #[test]
    fn hostile_headers_are_refused_with_their_cause() {
        let good = sample_files().remove(1).1;
        let text = String::from_utf8_lossy(&good).into_owned();
        for (from, to, needle) in [
            ("WIDTH 4", "WIDTH 5", "is not POINTS"),
            ("SIZE 4 4 4 4 4", "SIZE 4 4 4 4", "SIZE has 4"),
            ("TYPE F F F U U", "TYPE F F F U Q", "not a PCD type"),
            ("POINTS 12", "POINTS 99999999999", "expected a count"),
            ("DATA binary", "DATA zip", "expected ascii"),
            (
                "FIELDS x y z rgba label",
                "FIELDS a y z rgba label",
                "no field x",
            ),
            ("VERSION 0.7", "VERSION 9", "VERSION 9"),
        ] {
            let bytes = text.replacen(from, to, 1).into_bytes();
            let e = parse_pcd(Path::new("f.pcd"), &bytes).expect_err(from);
            assert!(e.to_string().contains(needle), "{from}: {e}");
        }
        // Truncated data, and a compressed block that lies about its sizes.
        let e = parse_pcd(Path::new("f.pcd"), &good[..good.len() - 3]).expect_err("short");
        assert!(e.to_string().contains("truncated"), "{e}");
        let mut comp = sample_files().remove(2).1;
        let data_at = String::from_utf8_lossy(&comp)
            .find("DATA binary_compressed\n")
            .expect("data")
            + "DATA binary_compressed\n".len();
        comp[data_at + 4] ^= 0x10;
        let e = parse_pcd(Path::new("f.pcd"), &comp).expect_err("sizes");
        assert!(e.to_string().contains("uncompressed"), "{e}");
        assert!(parse_pcd(Path::new("f.pcd"), b"").is_err());
        assert!(parse_pcd(Path::new("f.pcd"), &[0xff; 100]).is_err());
    }
}
