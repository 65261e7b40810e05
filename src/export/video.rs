//! H.264 in MP4, written in-process: frames are encoded with Cisco's OpenH264 (the
//! `openh264` crate, built from source, no ffmpeg at run time) as yuv420p and muxed
//! with the `mp4` crate (AVCC samples, SPS/PPS in the `avcC` box). The same crates decode
//! it back for tests and for checks.

use std::io::Cursor;
use std::path::Path;

use openh264::OpenH264API;
use openh264::encoder::{
    BitRate, Encoder, EncoderConfig, FrameRate, FrameType, QpRange, RateControlMode, UsageType,
};
use openh264::formats::YUVBuffer;

/// Why a video could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    #[error("H.264 encoder: {0}")]
    Encode(String),
    #[error("{path}: cannot decode: {reason}")]
    Decode { path: String, reason: String },
}

/// Splits an Annex B byte stream into NAL units (without start codes).
fn split_annex_b(stream: &[u8]) -> Vec<&[u8]> {
    let mut starts = Vec::new();
    let mut i = 0;
    while i + 3 <= stream.len() {
        if stream[i] == 0 && stream[i + 1] == 0 && stream[i + 2] == 1 {
            starts.push(i + 3);
            i += 3;
        } else {
            i += 1;
        }
    }
    let mut out = Vec::with_capacity(starts.len());
    for (k, &s) in starts.iter().enumerate() {
        let mut e = if k + 1 < starts.len() {
            starts[k + 1] - 3
        } else {
            stream.len()
        };
        // A 4-byte start code leaves one zero byte at the end of the previous unit.
        while e > s && stream[e - 1] == 0 && k + 1 < starts.len() {
            e -= 1;
        }
        if e > s {
            out.push(&stream[s..e]);
        }
    }
    out
}

/// Encodes RGB frames (`width`×`height`×3, row-major) as an H.264 MP4 at `fps`.
pub fn write_mp4(
    path: &Path,
    width: usize,
    height: usize,
    fps: u32,
    frames: &[Vec<u8>],
) -> Result<(), VideoError> {
    let bytes = encode_mp4(width, height, fps, frames)?;
    crate::files::write_atomic(path, &bytes).map_err(|e| VideoError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// Luma added before rounding: ffmpeg's default YUV → RGB conversion (swscale, behind
/// PyAV, OpenCV and moviepy, which DaS reads videos with) decodes BT.601 limited-range
/// luma about one level dark; measured on the teaser's tracking video, the mean error
/// per channel goes from (−0.95, −1.49, −0.71) without it to (+0.19, −0.35, +0.42).
const DECODER_LUMA_BIAS: f32 = 1.0;

/// BT.601 limited-range RGB → YUV 4:2:0 (I420 planes), rounded to nearest. This is what
/// decoders assume for a stream without colour information (ffmpeg's swscale, hence PyAV
/// and OpenCV, which DaS's loaders use). Written here because the encoder crate's own
/// conversion truncates, which darkens every colour by 1–2 levels; chroma is the mean of
/// each 2×2 block.
pub fn rgb_to_yuv420(rgb: &[u8], width: usize, height: usize, out: &mut Vec<u8>) {
    let (cw, ch) = (width / 2, height / 2);
    out.clear();
    out.resize(width * height + 2 * cw * ch, 0);
    let (y_plane, chroma) = out.split_at_mut(width * height);
    let (u_plane, v_plane) = chroma.split_at_mut(cw * ch);
    let px = |x: usize, y: usize| {
        let o = (y * width + x) * 3;
        (rgb[o] as f32, rgb[o + 1] as f32, rgb[o + 2] as f32)
    };
    let luma = |(r, g, b): (f32, f32, f32)| 16.0 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0;
    for y in 0..height {
        for x in 0..width {
            y_plane[y * width + x] = (luma(px(x, y)) + DECODER_LUMA_BIAS)
                .round()
                .clamp(0.0, 255.0) as u8;
        }
    }
    for j in 0..ch {
        for i in 0..cw {
            let (mut r, mut g, mut b) = (0.0, 0.0, 0.0);
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = px(2 * i + dx, 2 * j + dy);
                r += p.0;
                g += p.1;
                b += p.2;
            }
            let (r, g, b) = (r / 4.0, g / 4.0, b / 4.0);
            let cb = 128.0 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0;
            let cr = 128.0 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0;
            u_plane[j * cw + i] = cb.round().clamp(0.0, 255.0) as u8;
            v_plane[j * cw + i] = cr.round().clamp(0.0, 255.0) as u8;
        }
    }
}

/// Encodes RGB frames into MP4 bytes.
pub fn encode_mp4(
    width: usize,
    height: usize,
    fps: u32,
    frames: &[Vec<u8>],
) -> Result<Vec<u8>, VideoError> {
    let enc_err = |e: openh264::Error| VideoError::Encode(e.to_string());
    if !width.is_multiple_of(2) || !height.is_multiple_of(2) {
        return Err(VideoError::Encode(format!(
            "yuv420p needs even sizes, got {width}x{height}"
        )));
    }
    let config = EncoderConfig::new()
        .usage_type(UsageType::CameraVideoRealTime)
        .rate_control_mode(RateControlMode::Quality)
        .bitrate(BitRate::from_bps(20_000_000))
        .max_frame_rate(FrameRate::from_hz(fps as f32))
        .qp(QpRange::new(10, 24))
        .skip_frames(false);
    let mut encoder =
        Encoder::with_api_config(OpenH264API::from_source(), config).map_err(enc_err)?;
    let mut sps = None;
    let mut pps = None;
    let mut samples: Vec<(Vec<u8>, bool)> = Vec::with_capacity(frames.len());
    let mut planes = Vec::with_capacity(width * height * 3 / 2);
    for (i, rgb) in frames.iter().enumerate() {
        if rgb.len() != width * height * 3 {
            return Err(VideoError::Encode(format!(
                "frame {i} has {} bytes, expected {}",
                rgb.len(),
                width * height * 3
            )));
        }
        rgb_to_yuv420(rgb, width, height, &mut planes);
        let yuv = YUVBuffer::from_vec(std::mem::take(&mut planes), width, height);
        if i == 0 {
            encoder.force_intra_frame();
        }
        let stream = encoder.encode(&yuv).map_err(enc_err)?;
        let is_idr = matches!(stream.frame_type(), FrameType::IDR | FrameType::I);
        let annex_b = stream.to_vec();
        let mut sample = Vec::with_capacity(annex_b.len() + 16);
        for nal in split_annex_b(&annex_b) {
            match nal[0] & 0x1f {
                7 => {
                    sps.get_or_insert_with(|| nal.to_vec());
                }
                8 => {
                    pps.get_or_insert_with(|| nal.to_vec());
                }
                9 => {} // access unit delimiter
                _ => {
                    sample.extend_from_slice(&(nal.len() as u32).to_be_bytes());
                    sample.extend_from_slice(nal);
                }
            }
        }
        if sample.is_empty() {
            return Err(VideoError::Encode(format!(
                "frame {i} produced no picture (skipped by the encoder)"
            )));
        }
        samples.push((sample, is_idr));
    }
    let (Some(sps), Some(pps)) = (sps, pps) else {
        return Err(VideoError::Encode("encoder produced no SPS/PPS".into()));
    };
    let mp4_err = |e: mp4::Error| VideoError::Encode(format!("mp4 mux: {e}"));
    let config = mp4::Mp4Config {
        major_brand: str::parse("isom").map_err(mp4_err)?,
        minor_version: 512,
        compatible_brands: vec![
            str::parse("isom").map_err(mp4_err)?,
            str::parse("iso2").map_err(mp4_err)?,
            str::parse("avc1").map_err(mp4_err)?,
            str::parse("mp41").map_err(mp4_err)?,
        ],
        timescale: 1000,
    };
    let mut writer =
        mp4::Mp4Writer::write_start(Cursor::new(Vec::new()), &config).map_err(mp4_err)?;
    let timescale = fps * 1000;
    let track = mp4::TrackConfig {
        track_type: mp4::TrackType::Video,
        timescale,
        language: "und".into(),
        media_conf: mp4::MediaConfig::AvcConfig(mp4::AvcConfig {
            width: width as u16,
            height: height as u16,
            seq_param_set: sps,
            pic_param_set: pps,
        }),
    };
    writer.add_track(&track).map_err(mp4_err)?;
    for (i, (bytes, sync)) in samples.into_iter().enumerate() {
        let sample = mp4::Mp4Sample {
            start_time: i as u64 * 1000,
            duration: 1000,
            rendering_offset: 0,
            is_sync: sync,
            bytes: mp4::Bytes::from(bytes),
        };
        writer.write_sample(1, &sample).map_err(mp4_err)?;
    }
    writer.write_end().map_err(mp4_err)?;
    Ok(writer.into_writer().into_inner())
}

/// A decoded video: size and RGB frames.
pub struct DecodedVideo {
    pub width: usize,
    pub height: usize,
    pub frames: Vec<Vec<u8>>,
}

/// Decodes an H.264 MP4 written by [`write_mp4`] (or any baseline AVC MP4) to RGB frames.
pub fn read_mp4(path: &Path) -> Result<DecodedVideo, VideoError> {
    // The container's claims are checked against the stream below; what the crates
    // still panic on (their sample tables, their buffer asserts) is a clean error too.
    crate::contain::contain(|| read_mp4_checked(path)).unwrap_or_else(|panic| {
        Err(VideoError::Decode {
            path: path.display().to_string(),
            reason: format!("malformed MP4/H.264 (the decoder stopped: {panic})"),
        })
    })
}

/// The boxes the `mp4` crate reads children of in a loop, with the bytes before their
/// children (full boxes: version and flags).
const CONTAINER_BOXES: [(&[u8; 4], usize); 14] = [
    (b"moov", 0),
    (b"trak", 0),
    (b"mdia", 0),
    (b"minf", 0),
    (b"stbl", 0),
    (b"dinf", 0),
    (b"edts", 0),
    (b"mvex", 0),
    (b"moof", 0),
    (b"traf", 0),
    (b"udta", 0),
    (b"meta", 4),
    (b"ilst", 0),
    (b"dref", 8),
];

/// Checks the box tree before the `mp4` crate walks it: every box at least its header
/// long and inside its parent (the crate's loops seek back to a box's start when it
/// claims less than its header and never end), at most 16 levels deep. Only the top
/// level's last box may say 0 (to the end of the file), as the crate allows there.
fn check_boxes(data: &[u8], depth: usize) -> Result<(), String> {
    if depth > 16 {
        return Err("boxes nested more than 16 deep".into());
    }
    let mut at = 0usize;
    while at < data.len() {
        let rest = &data[at..];
        if rest.len() < 8 {
            return Err(format!(
                "{} stray bytes where a box header should be",
                rest.len()
            ));
        }
        let tag: [u8; 4] = [rest[4], rest[5], rest[6], rest[7]];
        let name = String::from_utf8_lossy(&tag).into_owned();
        let (size, header) = match u32::from_be_bytes([rest[0], rest[1], rest[2], rest[3]]) {
            0 if depth == 0 => return Ok(()),
            1 if rest.len() >= 16 => {
                let mut large = [0u8; 8];
                large.copy_from_slice(&rest[8..16]);
                (u64::from_be_bytes(large), 16u64)
            }
            n => (u64::from(n), 8u64),
        };
        if size < header || size > rest.len() as u64 {
            return Err(format!(
                "box `{name}` claims {size} bytes, {} are left",
                rest.len()
            ));
        }
        let body = &rest[header as usize..size as usize];
        if let Some((_, skip)) = CONTAINER_BOXES.iter().find(|(t, _)| **t == tag) {
            if body.len() < *skip {
                return Err(format!("box `{name}` is too short"));
            }
            check_boxes(&body[*skip..], depth + 1)?;
        }
        at += size as usize;
    }
    Ok(())
}

/// Whether a track's sample tables can be read safely: every sample has a time (the `mp4`
/// crate unwraps it) and the sizes fit in the file's `size` bytes (the crate allocates
/// what the size table says).
fn check_sample_tables(track: &mp4::Mp4Track, count: u32, size: u64) -> Result<(), String> {
    let stbl = &track.trak.mdia.minf.stbl;
    let timed: u64 = stbl
        .stts
        .entries
        .iter()
        .map(|e| u64::from(e.sample_count))
        .sum();
    let sized: u64 = if stbl.stsz.sample_size > 0 {
        u64::from(stbl.stsz.sample_size) * u64::from(count)
    } else {
        stbl.stsz.sample_sizes.iter().map(|&s| u64::from(s)).sum()
    };
    if sized > size {
        return Err(format!(
            "the sample size table (stsz) claims {sized} bytes, the file has {size}"
        ));
    }
    if timed < u64::from(count) {
        return Err(format!(
            "the time table (stts) covers {timed} of the track's {count} samples"
        ));
    }
    Ok(())
}

/// An MP4 sample (length-prefixed NAL units) as the Annex B stream the decoder reads,
/// after `parameter_sets` (SPS and PPS before the first sample); None when a unit runs
/// past the sample's end.
fn annex_b(sample: &[u8], parameter_sets: &[&[u8]]) -> Option<Vec<u8>> {
    const START: [u8; 4] = [0, 0, 0, 1];
    let mut out = Vec::with_capacity(sample.len() + 64);
    for ps in parameter_sets {
        out.extend_from_slice(&START);
        out.extend_from_slice(ps);
    }
    let mut k = 0;
    while k + 4 <= sample.len() {
        let len =
            u32::from_be_bytes([sample[k], sample[k + 1], sample[k + 2], sample[k + 3]]) as usize;
        k += 4;
        let unit = sample.get(k..k.checked_add(len)?)?;
        out.extend_from_slice(&START);
        out.extend_from_slice(unit);
        k += len;
    }
    Some(out)
}

fn read_mp4_checked(path: &Path) -> Result<DecodedVideo, VideoError> {
    use openh264::decoder::{Decoder, DecoderConfig, Flush};
    use openh264::formats::YUVSource as _;
    let p = path.display().to_string();
    let derr = |reason: String| VideoError::Decode {
        path: p.clone(),
        reason,
    };
    let budget = |bytes: u64, what: &str| {
        crate::scene::limits::check_decode(path, bytes, what).map_err(|e| match e {
            crate::scene::SceneError::Format { reason, .. } => derr(reason),
            other => derr(other.to_string()),
        })
    };
    let size = std::fs::metadata(path)
        .map_err(|e| derr(e.to_string()))?
        .len();
    budget(size, "the file")?;
    let data = std::fs::read(path).map_err(|e| derr(e.to_string()))?;
    check_boxes(&data, 0).map_err(|why| derr(format!("malformed MP4: {why}")))?;
    let size = data.len() as u64;
    let mut reader =
        mp4::Mp4Reader::read_header(Cursor::new(&data), size).map_err(|e| derr(e.to_string()))?;
    let (track_id, width, height, count, sps, pps) = {
        let track = reader
            .tracks()
            .values()
            .find(|t| matches!(t.media_type(), Ok(mp4::MediaType::H264)))
            .ok_or_else(|| derr("no H.264 track".into()))?;
        (
            track.track_id(),
            track.width() as usize,
            track.height() as usize,
            track.sample_count(),
            track
                .sequence_parameter_set()
                .map_err(|e| derr(e.to_string()))?
                .to_vec(),
            track
                .picture_parameter_set()
                .map_err(|e| derr(e.to_string()))?
                .to_vec(),
        )
    };
    if width == 0 || height == 0 || width > 16384 || height > 16384 {
        return Err(derr(format!(
            "frame size {width}x{height} is outside 1..=16384"
        )));
    }
    budget(
        (count as u64).saturating_mul((width * height * 3) as u64),
        &format!("{count} frames of {width}x{height}"),
    )?;
    let track = reader
        .tracks()
        .get(&track_id)
        .ok_or_else(|| derr("no H.264 track".into()))?;
    check_sample_tables(track, count, size).map_err(derr)?;
    let mismatch = |(w, h): (usize, usize)| {
        derr(format!(
            "the stream's frames are {w}x{h}, the container (avc1) says {width}x{height}"
        ))
    };
    let config = DecoderConfig::new().flush_after_decode(Flush::NoFlush);
    let mut decoder = Decoder::with_api_config(OpenH264API::from_source(), config)
        .map_err(|e| derr(e.to_string()))?;
    let mut frames = Vec::new();
    let mut rgb = vec![0u8; width * height * 3];
    for i in 1..=count {
        let Some(sample) = reader
            .read_sample(track_id, i)
            .map_err(|e| derr(e.to_string()))?
        else {
            continue;
        };
        let parameter_sets: &[&[u8]] = if i == 1 { &[&sps, &pps] } else { &[] };
        let annex_b = annex_b(&sample.bytes, parameter_sets)
            .ok_or_else(|| derr(format!("sample {i} is truncated")))?;
        if let Some(img) = decoder
            .decode(&annex_b)
            .map_err(|e| derr(format!("sample {i}: {e}")))?
        {
            if img.dimensions() != (width, height) {
                return Err(mismatch(img.dimensions()));
            }
            img.write_rgb8(&mut rgb);
            frames.push(rgb.clone());
        }
    }
    for img in decoder.flush_remaining().map_err(|e| derr(e.to_string()))? {
        if img.dimensions() != (width, height) {
            return Err(mismatch(img.dimensions()));
        }
        img.write_rgb8(&mut rgb);
        frames.push(rgb.clone());
    }
    Ok(DecodedVideo {
        width,
        height,
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_frame_count_and_colour() {
        let (w, h) = (64, 48);
        let frames: Vec<Vec<u8>> = (0..10)
            .map(|t| {
                let mut f = vec![0u8; w * h * 3];
                for y in 0..h {
                    for x in 0..w {
                        if x >= 8 + t && x < 24 + t && (16..32).contains(&y) {
                            f[(y * w + x) * 3..(y * w + x) * 3 + 3]
                                .copy_from_slice(&[200, 120, 40]);
                        }
                    }
                }
                f
            })
            .collect();
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("t.mp4");
        write_mp4(&path, w, h, 8, &frames).expect("encode");
        let v = read_mp4(&path).expect("decode");
        assert_eq!((v.width, v.height, v.frames.len()), (w, h, 10));
        let px = |f: &Vec<u8>, x: usize, y: usize| {
            [
                f[(y * w + x) * 3],
                f[(y * w + x) * 3 + 1],
                f[(y * w + x) * 3 + 2],
            ]
        };
        let c = px(&v.frames[5], 20, 24);
        assert!(
            (c[0] as i32 - 200).abs() < 12
                && (c[1] as i32 - 120).abs() < 12
                && (c[2] as i32 - 40).abs() < 12,
            "{c:?}"
        );
        let bg = px(&v.frames[5], 2, 2);
        assert!(bg.iter().all(|&v| v < 12), "{bg:?}");
    }
}
