//! PLY point clouds (ascii, binary little/big endian; with or without colours), read and
//! written with the `ply-rs-bw` crate. Used for viewing and as extra obstacle geometry.

use std::path::Path;

use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{
    Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyDef, PropertyType,
    ScalarType,
};

use super::SceneError;

/// A point cloud: positions (metres) and optional sRGB colours.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    pub points: Vec<[f32; 3]>,
    pub colors: Option<Vec<[u8; 3]>>,
}

/// Upper bound on vertices accepted from a header (guards absurd counts).
pub const MAX_PLY_VERTICES: usize = 50_000_000;

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

/// Reads the `vertex` element of a PLY file.
pub fn read_ply(path: &Path) -> Result<PointCloud, SceneError> {
    let file = std::fs::File::open(path).map_err(|e| SceneError::io(path, e))?;
    let mut reader = ply_rs_bw::parser::Reader::new(std::io::BufReader::new(file));
    let parser = Parser::<DefaultElement>::new();
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| SceneError::format(path, format!("invalid PLY header: {e}")))?;
    // Each element row takes at least one byte in any encoding: a header declaring more
    // rows than the file has bytes is refused before the reader allocates them.
    let file_len = std::fs::metadata(path).map_or(0, |m| m.len());
    for (name, e) in &header.elements {
        if e.count as u64 > file_len {
            return Err(SceneError::format(
                path,
                format!(
                    "element `{name}` declares {} rows but the file has only {file_len} bytes",
                    e.count
                ),
            ));
        }
        let row = (e.properties.len().max(1) as u64).saturating_mul(16);
        super::limits::check_decode(
            path,
            (e.count as u64).saturating_mul(row),
            "the PLY elements",
        )?;
    }
    let vertex_def = header
        .elements
        .get("vertex")
        .ok_or_else(|| SceneError::format(path, "PLY has no `vertex` element"))?;
    if vertex_def.count > MAX_PLY_VERTICES {
        return Err(SceneError::format(
            path,
            format!(
                "absurd vertex count {} (max {MAX_PLY_VERTICES})",
                vertex_def.count
            ),
        ));
    }
    for axis in ["x", "y", "z"] {
        if !vertex_def.properties.contains_key(axis) {
            return Err(SceneError::format(
                path,
                format!("vertex has no `{axis}` property"),
            ));
        }
    }
    let has_color = ["red", "green", "blue"]
        .iter()
        .all(|c| vertex_def.properties.contains_key(*c));
    let payload = parser
        .read_payload(&mut reader, &header)
        .map_err(|e| SceneError::format(path, format!("truncated or corrupt PLY data: {e}")))?;
    let vertices = payload
        .get("vertex")
        .ok_or_else(|| SceneError::format(path, "PLY has no vertex data"))?;
    let mut cloud = PointCloud {
        points: Vec::with_capacity(vertices.len()),
        colors: has_color.then(|| Vec::with_capacity(vertices.len())),
    };
    for v in vertices {
        let get = |k: &str| v.get(k).and_then(scalar);
        let (Some(x), Some(y), Some(z)) = (get("x"), get("y"), get("z")) else {
            return Err(SceneError::format(path, "vertex with non-scalar x/y/z"));
        };
        cloud.points.push([x as f32, y as f32, z as f32]);
        if let Some(colors) = cloud.colors.as_mut() {
            let c = |k: &str| {
                let value = get(k).unwrap_or(0.0);
                // Float colours are in [0,1]; integer colours in [0,255].
                let is_float = matches!(v.get(k), Some(Property::Float(_) | Property::Double(_)));
                let scaled = if is_float { value * 255.0 } else { value };
                scaled.round().clamp(0.0, 255.0) as u8
            };
            colors.push([c("red"), c("green"), c("blue")]);
        }
    }
    if vertices.len() != vertex_def.count {
        return Err(SceneError::format(path, "truncated PLY vertex data"));
    }
    Ok(cloud)
}

/// Writes a point cloud as PLY (`binary` = little endian, else ascii).
pub fn write_ply(path: &Path, cloud: &PointCloud, binary: bool) -> Result<(), SceneError> {
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = if binary {
        Encoding::BinaryLittleEndian
    } else {
        Encoding::Ascii
    };
    let mut vertex = ElementDef::new("vertex".to_string());
    for axis in ["x", "y", "z"] {
        vertex.properties.add(PropertyDef::new(
            axis.to_string(),
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    if cloud.colors.is_some() {
        for c in ["red", "green", "blue"] {
            vertex.properties.add(PropertyDef::new(
                c.to_string(),
                PropertyType::Scalar(ScalarType::UChar),
            ));
        }
    }
    ply.header.elements.add(vertex);
    let mut rows = Vec::with_capacity(cloud.points.len());
    for (i, p) in cloud.points.iter().enumerate() {
        let mut e = DefaultElement::new();
        e.insert("x".to_string(), Property::Float(p[0]));
        e.insert("y".to_string(), Property::Float(p[1]));
        e.insert("z".to_string(), Property::Float(p[2]));
        if let Some(colors) = &cloud.colors {
            let c = colors.get(i).copied().unwrap_or([0, 0, 0]);
            e.insert("red".to_string(), Property::UChar(c[0]));
            e.insert("green".to_string(), Property::UChar(c[1]));
            e.insert("blue".to_string(), Property::UChar(c[2]));
        }
        rows.push(e);
    }
    ply.payload.insert("vertex".to_string(), rows);
    let mut out = Vec::new();
    ply_rs_bw::writer::Writer::new()
        .write_ply(&mut out, &mut ply)
        .map_err(|e| SceneError::format(path, format!("cannot write PLY: {e}")))?;
    crate::files::write_atomic(path, &out)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_and_binary_round_trip() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let cloud = PointCloud {
            points: vec![[0.0, 1.0, 2.0], [-1.5, 0.25, 3.0]],
            colors: Some(vec![[255, 0, 10], [1, 2, 3]]),
        };
        for binary in [false, true] {
            let path = dir.path().join(format!("c{binary}.ply"));
            write_ply(&path, &cloud, binary).expect("write");
            assert_eq!(read_ply(&path).expect("read"), cloud);
        }
        let plain = PointCloud {
            points: cloud.points.clone(),
            colors: None,
        };
        let path = dir.path().join("plain.ply");
        write_ply(&path, &plain, true).expect("write");
        assert_eq!(read_ply(&path).expect("read"), plain);
    }

    #[test]
    fn float_colours_and_truncation() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("f.ply");
        std::fs::write(
            &path,
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nproperty float red\nproperty float green\nproperty float blue\nend_header\n0 0 1 1 0 0.5\n",
        )
        .expect("write");
        let err = read_ply(&path).expect_err("truncated").to_string();
        assert!(err.contains("f.ply"), "{err}");
        std::fs::write(&path, "not a ply").expect("write");
        assert!(read_ply(&path).is_err());
    }
}
