//! Reading BVH text into a [`Clip`]: the hierarchy with an explicit stack, then the motion
//! rows, every problem a [`BvhError`] with its file and line.

use std::collections::HashMap;
use std::path::Path;

use glam::{DQuat, DVec3};

use crate::clip::Clip;
use crate::formats::sniff;
use crate::skeleton::{Channel, Joint, Skeleton};
use crate::timeline::Timeline;

use super::{BvhError, BvhErrorKind};

/// Reads the BVH file at `path`.
pub fn read(path: impl AsRef<Path>) -> Result<Clip, BvhError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| BvhError {
        path: Some(path.to_path_buf()),
        line: 0,
        kind: e.into(),
    })?;
    parse(&bytes, Some(path))
}

/// Parses BVH bytes or text; `path` only labels errors.
pub fn parse(bytes: impl AsRef<[u8]>, path: Option<&Path>) -> Result<Clip, BvhError> {
    let bytes = bytes.as_ref();
    if let Some(kind) = sniff::kind(bytes).filter(|&kind| kind != sniff::BVH) {
        return Err(BvhError {
            path: path.map(Path::to_path_buf),
            line: 1,
            kind: BvhErrorKind::NotBvh(kind),
        });
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        BvhError {
            path: path.map(Path::to_path_buf),
            line: line_of(bytes, at),
            kind: BvhErrorKind::NotUtf8 { byte: bytes[at] },
        }
    })?;
    parse_str(text, path)
}

/// Parses BVH text; `path` only labels errors.
pub(crate) fn parse_str(text: &str, path: Option<&Path>) -> Result<Clip, BvhError> {
    Parser::new(text).clip().map_err(|(line, kind)| BvhError {
        path: path.map(Path::to_path_buf),
        line,
        kind,
    })
}

/// The 1-based line of byte `at`.
fn line_of(bytes: &[u8], at: usize) -> usize {
    1 + bytes[..at].iter().filter(|&&b| b == b'\n').count()
}

/// An error before the path is attached: the line and what is wrong.
type Located = (usize, BvhErrorKind);

/// A joint while its block is being read.
struct Partial {
    name: String,
    parent: Option<usize>,
    offset: Option<DVec3>,
    channels: Option<Vec<Channel>>,
    end_site: Option<DVec3>,
}

/// The innermost open `{ ... }` block of the hierarchy.
enum Block {
    Joint { index: usize, opened: usize },
    EndSite { joint: usize, offset: Option<DVec3> },
}

/// A cursor over the text that knows its line.
#[derive(Clone, Copy)]
struct Parser<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
}

#[inline]
fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\x0c' | b'\x0b')
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Parser<'a> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        Parser {
            text,
            pos: 0,
            line: 1,
        }
    }

    /// The next whitespace-separated token and its line, or `None` at the end.
    fn token(&mut self) -> Option<(&'a str, usize)> {
        let b = self.text.as_bytes();
        while self.pos < b.len() && (is_blank(b[self.pos]) || b[self.pos] == b'\n') {
            if b[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos == b.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < b.len() && !is_blank(b[self.pos]) && b[self.pos] != b'\n' {
            self.pos += 1;
        }
        Some((&self.text[start..self.pos], self.line))
    }

    /// The next token without consuming it.
    fn peek(&self) -> Option<&'a str> {
        let mut ahead = *self;
        ahead.token().map(|(t, _)| t)
    }

    /// The next token, or a truncation error naming what was `expected`.
    fn require(&mut self, expected: &'static str) -> Result<(&'a str, usize), Located> {
        match self.token() {
            Some(found) => Ok(found),
            None => Err((self.line, BvhErrorKind::Truncated { expected })),
        }
    }

    /// Consumes the token `word` or fails.
    fn expect(&mut self, word: &'static str, expected: &'static str) -> Result<(), Located> {
        let (tok, line) = self.require(expected)?;
        if tok == word {
            Ok(())
        } else {
            Err(unexpected(line, expected, tok))
        }
    }

    /// The rest of the current line, trimmed (a joint name may contain spaces).
    fn rest_of_line(&mut self) -> &'a str {
        let rest = &self.text[self.pos..];
        let end = rest.find('\n').unwrap_or(rest.len());
        self.pos += end;
        rest[..end].trim()
    }

    /// A finite number token.
    fn number(&mut self, what: &'static str) -> Result<f64, Located> {
        let (tok, line) = self.require(what)?;
        parse_finite(tok, what).map_err(|kind| (line, kind))
    }

    fn vec3(&mut self, what: &'static str) -> Result<DVec3, Located> {
        Ok(DVec3::new(
            self.number(what)?,
            self.number(what)?,
            self.number(what)?,
        ))
    }

    /// A joint name after ROOT/JOINT, then its `{` (which may end the name's line).
    fn joint_header(&mut self, keyword: &'static str) -> Result<(String, usize), Located> {
        let line = self.line;
        let rest = self.rest_of_line();
        let (name, brace) = match rest.strip_suffix('{') {
            Some(name) => (name.trim_end(), true),
            None => (rest, false),
        };
        if name.is_empty() {
            return Err((line, BvhErrorKind::MissingName(keyword)));
        }
        if !brace {
            self.expect("{", "`{` after the joint name")?;
        }
        Ok((name.to_string(), line))
    }

    /// `CHANNELS n name...`, checking that exactly `n` known, distinct names follow.
    fn channels(&mut self, line: usize) -> Result<Vec<Channel>, Located> {
        let (tok, _) = self.require("the channel count")?;
        let declared: usize = tok.parse().map_err(|_| {
            (
                line,
                BvhErrorKind::BadNumber {
                    what: "channel count",
                    found: tok.to_string(),
                },
            )
        })?;
        let mut channels = Vec::with_capacity(declared.min(6));
        while self.peek().is_some_and(|t| !is_keyword(t)) {
            let (tok, tok_line) = self.require("a channel name")?;
            let channel = Channel::from_name(tok)
                .ok_or_else(|| (tok_line, BvhErrorKind::UnknownChannel(tok.to_string())))?;
            if channels.contains(&channel) {
                return Err((tok_line, BvhErrorKind::RepeatedChannel(channel.name())));
            }
            channels.push(channel);
        }
        if channels.len() != declared {
            return Err((
                line,
                BvhErrorKind::ChannelCount {
                    declared,
                    found: channels.len(),
                },
            ));
        }
        Ok(channels)
    }

    /// The whole file.
    fn clip(mut self) -> Result<Clip, Located> {
        match self.token() {
            None => return Err((self.line, BvhErrorKind::Empty)),
            Some(("HIERARCHY", _)) => {}
            Some((tok, line)) => return Err(unexpected(line, "`HIERARCHY`", tok)),
        }
        let joints = self.hierarchy()?;
        let hierarchy_end = self.line;
        let skeleton = Skeleton::new(joints).map_err(|e| (hierarchy_end, e.into()))?;
        self.motion(skeleton)
    }

    /// The joints up to and including the `MOTION` keyword.
    fn hierarchy(&mut self) -> Result<Vec<Joint>, Located> {
        let mut joints: Vec<Partial> = Vec::new();
        let mut stack: Vec<Block> = Vec::new();
        let mut first_line: HashMap<String, usize> = HashMap::new();
        loop {
            let Some((tok, line)) = self.token() else {
                let line = self.line;
                return Err(
                    match stack.iter().rev().find_map(|b| match b {
                        Block::Joint { index, opened } => Some((*index, *opened)),
                        Block::EndSite { .. } => None,
                    }) {
                        Some((index, opened)) => (
                            line,
                            BvhErrorKind::MissingBrace {
                                joint: joints[index].name.clone(),
                                opened,
                            },
                        ),
                        None => (
                            line,
                            BvhErrorKind::Truncated {
                                expected: "`MOTION`",
                            },
                        ),
                    },
                );
            };
            let top = stack.last_mut();
            match (tok, top) {
                ("ROOT", None) | ("JOINT", Some(Block::Joint { .. })) => {
                    let parent = match stack.last() {
                        Some(Block::Joint { index, .. }) => Some(*index),
                        _ => None,
                    };
                    let keyword = if parent.is_some() { "JOINT" } else { "ROOT" };
                    let (name, opened) = self.joint_header(keyword)?;
                    if let Some(&first) = first_line.get(&name) {
                        return Err((opened, BvhErrorKind::DuplicateJoint { name, first }));
                    }
                    first_line.insert(name.clone(), opened);
                    stack.push(Block::Joint {
                        index: joints.len(),
                        opened,
                    });
                    joints.push(Partial {
                        name,
                        parent,
                        offset: None,
                        channels: None,
                        end_site: None,
                    });
                }
                ("End", Some(&mut Block::Joint { index, .. })) => {
                    self.expect("Site", "`Site` after `End`")?;
                    self.expect("{", "`{` after `End Site`")?;
                    if joints[index].end_site.is_some() {
                        let name = joints[index].name.clone();
                        return Err((line, BvhErrorKind::RepeatedEndSite(name)));
                    }
                    stack.push(Block::EndSite {
                        joint: index,
                        offset: None,
                    });
                }
                ("OFFSET", Some(block)) => {
                    let slot = match block {
                        Block::Joint { index, .. } => &mut joints[*index].offset,
                        Block::EndSite { offset, .. } => offset,
                    };
                    if slot.is_some() {
                        return Err((line, BvhErrorKind::RepeatedOffset));
                    }
                    *slot = Some(self.vec3("OFFSET")?);
                }
                ("CHANNELS", Some(&mut Block::Joint { index, .. })) => {
                    if joints[index].channels.is_some() {
                        let name = joints[index].name.clone();
                        return Err((line, BvhErrorKind::RepeatedChannels(name)));
                    }
                    joints[index].channels = Some(self.channels(line)?);
                }
                ("}", Some(_)) => match stack.pop() {
                    Some(Block::Joint { index, .. }) if joints[index].offset.is_none() => {
                        let name = joints[index].name.clone();
                        return Err((line, BvhErrorKind::MissingOffset(name)));
                    }
                    Some(Block::EndSite { joint, offset }) => {
                        let offset = offset.ok_or_else(|| {
                            let name = format!("{} End Site", joints[joint].name);
                            (line, BvhErrorKind::MissingOffset(name))
                        })?;
                        joints[joint].end_site = Some(offset);
                    }
                    _ => {}
                },
                ("}", None) => return Err((line, BvhErrorKind::ExtraBrace)),
                ("MOTION", None) if !joints.is_empty() => break,
                ("MOTION", Some(_)) => {
                    let (index, opened) = stack
                        .iter()
                        .rev()
                        .find_map(|b| match b {
                            Block::Joint { index, opened } => Some((*index, *opened)),
                            Block::EndSite { .. } => None,
                        })
                        .unwrap_or((0, 0));
                    let joint = joints[index].name.clone();
                    return Err((line, BvhErrorKind::MissingBrace { joint, opened }));
                }
                (tok, None) => {
                    let expected = if joints.is_empty() {
                        "`ROOT`"
                    } else {
                        "`ROOT` or `MOTION` (an extra `}` above?)"
                    };
                    return Err(unexpected(line, expected, tok));
                }
                (tok, Some(Block::EndSite { .. })) => {
                    return Err(unexpected(line, "`OFFSET` or `}` in an End Site", tok));
                }
                (tok, Some(Block::Joint { .. })) => {
                    return Err(unexpected(
                        line,
                        "`OFFSET`, `CHANNELS`, `JOINT`, `End Site` or `}`",
                        tok,
                    ));
                }
            }
        }
        Ok(joints
            .into_iter()
            .map(|p| Joint {
                name: p.name,
                parent: p.parent,
                offset: p.offset.unwrap_or(DVec3::ZERO),
                channels: p.channels.unwrap_or_default(),
                end_site: p.end_site,
            })
            .collect())
    }

    /// `Frames:`, `Frame Time:` and the motion rows.
    fn motion(mut self, skeleton: Skeleton) -> Result<Clip, Located> {
        let (tok, frames_line) = self.require("`Frames:`")?;
        let declared = match tok.strip_prefix("Frames:") {
            Some("") => self.require("the number of frames")?.0,
            Some(rest) => rest,
            None => return Err(unexpected(frames_line, "`Frames:`", tok)),
        };
        let declared: u64 = declared.parse().map_err(|_| {
            (
                frames_line,
                BvhErrorKind::BadNumber {
                    what: "Frames: needs a whole number",
                    found: declared.to_string(),
                },
            )
        })?;
        if declared == 0 {
            return Err((frames_line, BvhErrorKind::NoFrames));
        }
        self.expect("Frame", "`Frame Time:`")?;
        let (tok, time_line) = self.require("`Time:`")?;
        let step_text = match tok.strip_prefix("Time:") {
            Some("") => self.require("the frame time")?.0,
            Some(rest) => rest,
            None => return Err(unexpected(time_line, "`Frame Time:`", tok)),
        };
        let step: f64 = step_text.parse().unwrap_or(f64::NAN);
        if !(step.is_finite() && step > 0.0) {
            return Err((time_line, BvhErrorKind::BadFrameTime(step_text.to_string())));
        }
        let trailing = self.rest_of_line();
        if !trailing.is_empty() {
            return Err(unexpected(time_line, "the end of the line", trailing));
        }
        let rows = Rows::new(&skeleton);
        if rows.width == 0 {
            return Err((frames_line, BvhErrorKind::NoChannels));
        }
        let (rotations, translations) = rows.read(&mut self, declared)?;
        let timeline = Timeline::uniform(0.0, step, rotations.len() / skeleton.len())
            .map_err(|_| (time_line, BvhErrorKind::BadFrameTime(step_text.to_string())))?;
        let end = self.line;
        Clip::new(skeleton, timeline, rotations, translations).map_err(|e| (end, e.into()))
    }
}

/// How the values of a motion row map onto the joints.
struct Rows<'s> {
    skeleton: &'s Skeleton,
    /// Values per row (the total channel count).
    width: usize,
}

impl<'s> Rows<'s> {
    fn new(skeleton: &'s Skeleton) -> Rows<'s> {
        Rows {
            skeleton,
            width: skeleton.channel_count(),
        }
    }

    /// Reads exactly `declared` rows (blank lines skipped) into frame-major rotations and
    /// translations. The hot loop of the reader: plain byte scanning, one reused row buffer.
    fn read(&self, p: &mut Parser<'_>, declared: u64) -> Result<(Vec<DQuat>, Vec<DVec3>), Located> {
        let text = p.text;
        let b = text.as_bytes();
        let joints = self.skeleton.len();
        // Every value takes at least two bytes ("0 "), which bounds the rows the rest of the
        // text can hold whatever `Frames:` says.
        let can_hold = ((b.len() - p.pos) / (2 * self.width) + 1) as u64;
        let reserve = declared.min(can_hold) as usize * joints;
        let mut rotations = Vec::with_capacity(reserve);
        let mut translations = Vec::with_capacity(reserve);
        let mut row = vec![0.0; self.width];
        let mut rows: u64 = 0;
        let (mut pos, mut line) = (p.pos, p.line);
        // Skip the end of the `Frame Time:` line.
        if pos < b.len() && b[pos] == b'\n' {
            pos += 1;
            line += 1;
        }
        while pos < b.len() {
            let row_line = line;
            let mut count = 0;
            loop {
                while pos < b.len() && is_blank(b[pos]) {
                    pos += 1;
                }
                if pos == b.len() {
                    break;
                }
                if b[pos] == b'\n' {
                    pos += 1;
                    line += 1;
                    break;
                }
                let start = pos;
                // Fast path: parse the number straight off the bytes; anything unusual
                // (trailing characters, non-finite) goes through the checked parse below.
                let fast = match fast_float2::parse_partial::<f64, _>(&b[pos..]) {
                    Ok((v, n)) if v.is_finite() && ends_token(b, pos + n) => {
                        pos += n;
                        Some(v)
                    }
                    _ => None,
                };
                let value = match fast {
                    Some(v) => v,
                    None => {
                        while pos < b.len() && !is_blank(b[pos]) && b[pos] != b'\n' {
                            pos += 1;
                        }
                        parse_finite(&text[start..pos], "motion value")
                            .map_err(|kind| (row_line, kind))?
                    }
                };
                if count < self.width {
                    row[count] = value;
                }
                count += 1;
            }
            if count == 0 {
                continue;
            }
            if rows == declared {
                return Err((row_line, BvhErrorKind::TooManyRows { declared }));
            }
            if count != self.width {
                return Err((
                    row_line,
                    BvhErrorKind::RowLength {
                        expected: self.width,
                        found: count,
                    },
                ));
            }
            self.push_pose(&row, &mut rotations, &mut translations);
            rows += 1;
        }
        if rows < declared {
            return Err((
                line,
                BvhErrorKind::TooFewRows {
                    declared,
                    found: rows,
                },
            ));
        }
        p.pos = pos;
        p.line = line;
        Ok((rotations, translations))
    }

    /// Turns one row of channel values into every joint's local rotation and translation.
    #[inline]
    fn push_pose(&self, row: &[f64], rotations: &mut Vec<DQuat>, translations: &mut Vec<DVec3>) {
        let mut values = row.iter().copied();
        for joint in self.skeleton.joints() {
            let mut q = DQuat::IDENTITY;
            let mut t = joint.offset;
            for (&channel, v) in joint.channels.iter().zip(&mut values) {
                match channel {
                    Channel::Xposition => t.x = v,
                    Channel::Yposition => t.y = v,
                    Channel::Zposition => t.z = v,
                    Channel::Xrotation => q *= DQuat::from_rotation_x(v.to_radians()),
                    Channel::Yrotation => q *= DQuat::from_rotation_y(v.to_radians()),
                    Channel::Zrotation => q *= DQuat::from_rotation_z(v.to_radians()),
                }
            }
            rotations.push(q);
            translations.push(t);
        }
    }
}

/// Whether a token ends at byte `at` (whitespace or the end of the text).
#[inline]
fn ends_token(b: &[u8], at: usize) -> bool {
    at == b.len() || is_blank(b[at]) || b[at] == b'\n'
}

/// Words that end a CHANNELS list.
fn is_keyword(tok: &str) -> bool {
    matches!(
        tok,
        "JOINT" | "End" | "}" | "{" | "OFFSET" | "CHANNELS" | "MOTION" | "ROOT"
    )
}

fn unexpected(line: usize, expected: &'static str, found: &str) -> Located {
    (
        line,
        BvhErrorKind::Unexpected {
            expected,
            found: found.to_string(),
        },
    )
}

#[inline]
fn parse_finite(tok: &str, what: &'static str) -> Result<f64, BvhErrorKind> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(BvhErrorKind::NotFinite {
            what,
            found: tok.to_string(),
        }),
        Err(_) => Err(BvhErrorKind::BadNumber {
            what,
            found: tok.to_string(),
        }),
    }
}
