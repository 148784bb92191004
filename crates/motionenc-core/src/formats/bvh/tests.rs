use std::path::Path;

use glam::DVec3;
use motionenc_testdata::{bandai_sample, fixture_bvhs, skip_unless};

use super::*;
use crate::clip::Clip;
use crate::fk;
use crate::rotation::{rotation_angle_deg, Axis, EulerOrder};
use crate::timeline::Timeline;

/// Two joints, 9 channels, an End Site; line numbers in the comments of the error tests
/// refer to this text.
const BASE: &str = "\
HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
0 90 0 10 20 30 1 2 3
1 91 0 11 21 31 2 3 4
";

/// The motion rows of a BVH text as numbers, for comparing written angles with the source's.
fn motion_rows(text: &str) -> Vec<Vec<f64>> {
    let start = text.find("Frame Time").expect("has a Frame Time");
    text[start..]
        .lines()
        .skip(1)
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .filter(|r: &Vec<f64>| !r.is_empty())
        .collect()
}

/// The smallest angle difference (degrees) between two angles, whatever whole turns separate
/// them.
fn wrapped(d: f64) -> f64 {
    d - 360.0 * (d / 360.0).round()
}

/// The BVH text [`write()`] makes of `clip`.
fn text_of(clip: &Clip) -> String {
    let mut out = Vec::new();
    write(clip, &mut out).unwrap();
    String::from_utf8(out).unwrap()
}

/// Writes `clip`, parses it back and checks that everything survived: skeleton (offsets,
/// channel layouts, End Sites) and Frame Time exactly, rotations to 1e-4 degrees,
/// translations to 1e-4 file units.
fn assert_round_trip(clip: &Clip, what: &str) -> String {
    let text = text_of(clip);
    let back = parse_str(&text, None).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_eq!(back.skeleton(), clip.skeleton(), "{what}");
    assert_eq!(back.timeline(), clip.timeline(), "{what}");
    let worst_rotation = clip
        .all_rotations()
        .iter()
        .zip(back.all_rotations())
        .map(|(a, b)| rotation_angle_deg(*a, *b))
        .fold(0.0, f64::max);
    assert!(
        worst_rotation < 1e-4,
        "{what}: rotation off by {worst_rotation} deg"
    );
    let worst_translation = clip
        .all_translations()
        .iter()
        .zip(back.all_translations())
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0, f64::max);
    assert!(
        worst_translation < 1e-4,
        "{what}: translation off by {worst_translation}"
    );
    text
}

/// Checks that the written Euler angles of every 3-angle joint move from frame to frame no
/// more than the source's did (measured the shortest way round), so the writer introduces no
/// 360-degree jumps or branch flips.
fn assert_continuous(clip: &Clip, source: &str, written: &str, what: &str) {
    let (a, w) = (motion_rows(source), motion_rows(written));
    assert_eq!(a.len(), w.len(), "{what}");
    let mut start = 0;
    for joint in clip.skeleton().joints() {
        let rot: Vec<usize> = (0..joint.channels.len())
            .filter(|&k| joint.channels[k].is_rotation())
            .map(|k| start + k)
            .collect();
        start += joint.channels.len();
        if rot.len() != 3 {
            continue;
        }
        for f in 1..a.len() {
            let source_step: f64 = rot
                .iter()
                .map(|&c| wrapped(a[f][c] - a[f - 1][c]).powi(2))
                .sum::<f64>()
                .sqrt();
            let written_step: f64 = rot
                .iter()
                .map(|&c| (w[f][c] - w[f - 1][c]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                written_step <= source_step + 1e-3,
                "{what}: joint {} frame {f}: written angles move {written_step} deg, source {source_step}",
                joint.name
            );
        }
    }
}

#[test]
fn reads_the_base_clip() {
    let clip = parse_str(BASE, None).unwrap();
    let s = clip.skeleton();
    assert_eq!(s.len(), 2);
    assert_eq!(s.joints()[1].parent, Some(0));
    assert_eq!(s.joints()[1].end_site, Some(DVec3::new(0.0, 5.0, 0.0)));
    assert_eq!(s.joints()[1].euler_order(), Some(EulerOrder::ZXY));
    assert_eq!(clip.timeline(), &Timeline::uniform(0.0, 0.04, 2).unwrap());
    // Position channels replace the root's offset.
    assert_eq!(clip.translations(1)[0], DVec3::new(1.0, 91.0, 0.0));
    // A joint without position channels keeps its offset.
    assert_eq!(clip.translations(1)[1], DVec3::new(0.0, 10.0, 0.0));
    let expect = EulerOrder::ZXY.to_quat([2.0, 3.0, 4.0]);
    assert!(rotation_angle_deg(clip.rotations(1)[1], expect) < 1e-12);
    assert_round_trip(&clip, "base");
}

#[test]
fn reads_tabs_crlf_exponents_and_a_static_root() {
    let text = "HIERARCHY\r\nROOT Root\r\n{\r\n\tOFFSET\t0\t0\t0\r\n\tJOINT Hips {\r\n\t\tOFFSET 1e1 .5 -2.5E-1\r\n\t\tCHANNELS 6 Zrotation Yrotation Xrotation Xposition Yposition Zposition\r\n\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 1 0\r\n\t\t}\r\n\t}\r\n}\r\nMOTION\r\nFrames:\t1\r\nFrame Time:\t.0083333\r\n1.5e1\t0\t0\t3e0 +4 5\r\n\r\n";
    let clip = parse_str(text, None).unwrap();
    let s = clip.skeleton();
    assert_eq!(s.joints()[0].channels, vec![]);
    assert_eq!(s.joints()[1].offset, DVec3::new(10.0, 0.5, -0.25));
    assert_eq!(s.motion_root(), 1);
    assert_eq!(clip.translations(0)[1], DVec3::new(3.0, 4.0, 5.0));
    assert!(rotation_angle_deg(clip.rotations(0)[1], Axis::Z.rotation(15.0)) < 1e-12);
    assert_eq!(clip.timeline().step(), Some(0.0083333));
    let written = assert_round_trip(&clip, "crlf");
    assert!(written.contains("Frame Time: 0.0083333\n"), "{written}");
}

#[test]
fn keeps_any_channel_layout() {
    // Every Euler order, a lone rotation channel, two rotation channels, position only.
    let mut text = String::from(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n",
    );
    let layouts = [
        "3 Xrotation Yrotation Zrotation",
        "3 Xrotation Zrotation Yrotation",
        "3 Yrotation Xrotation Zrotation",
        "3 Yrotation Zrotation Xrotation",
        "6 Zrotation Xrotation Yrotation Zposition Xposition Yposition",
        "3 Zrotation Yrotation Xrotation",
        "1 Yrotation",
        "2 Xrotation Zrotation",
    ];
    for (i, l) in layouts.iter().enumerate() {
        text += &format!("JOINT j{i}\n{{\nOFFSET 1 2 3\nCHANNELS {l}\n");
    }
    text += &"}\n".repeat(layouts.len() + 1);
    text += "MOTION\nFrames: 3\nFrame Time: 0.1\n";
    let widths: usize = 3 + layouts
        .iter()
        .map(|l| l[..1].parse::<usize>().unwrap())
        .sum::<usize>();
    for f in 0..3 {
        let row: Vec<String> = (0..widths)
            .map(|k| format!("{}", (k as f64 * 37.0 + f as f64 * 11.0) % 170.0 - 85.0))
            .collect();
        text += &row.join(" ");
        text += "\n";
    }
    let clip = parse_str(&text, None).unwrap();
    let written = assert_round_trip(&clip, "layouts");
    assert_continuous(&clip, &text, &written, "layouts");
    let rows = motion_rows(&written);
    let source = motion_rows(&text);
    // One-axis and two-axis joints get their own angles back, not an equivalent triple.
    for (w, s) in rows.iter().zip(&source) {
        for (a, b) in w.iter().zip(s) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }
}

#[test]
fn round_trips_every_fixture() {
    let Some(files) = skip_unless(fixture_bvhs(), "fixtures") else {
        return;
    };
    assert!(files.len() >= 20);
    for path in files {
        let source = std::fs::read_to_string(&path).unwrap();
        let clip = read(&path).unwrap_or_else(|e| panic!("{e}"));
        let what = path.display().to_string();
        let declared: usize = source
            .split("Frames:")
            .nth(1)
            .and_then(|s| s.split_whitespace().next())
            .and_then(|s| s.parse().ok())
            .unwrap();
        assert_eq!(clip.frames(), declared, "{what}");
        let written = assert_round_trip(&clip, &what);
        assert_continuous(&clip, &source, &written, &what);
    }
}

#[test]
fn round_trips_bandai_sample() {
    let Some(files) = skip_unless(bandai_sample(20), "Bandai-Namco set") else {
        return;
    };
    assert_eq!(files.len(), 20);
    for path in files {
        let clip = read(&path).unwrap_or_else(|e| panic!("{e}"));
        let what = path.display().to_string();
        let s = clip.skeleton();
        assert_eq!(s.len(), 22, "{what}");
        assert!(s.joints().iter().all(|j| j.channels.len() == 6), "{what}");
        // The premise of "position channels replace the offset": in these files Spine's
        // position channels equal its OFFSET (adding them would double the bone).
        let spine = s.find("Spine").unwrap();
        for f in 0..clip.frames() {
            let d = clip.translations(f)[spine] - s.joints()[spine].offset;
            assert!(d.length() < 1e-4, "{what} frame {f}: {d}");
        }
        let source = std::fs::read_to_string(&path).unwrap();
        let written = assert_round_trip(&clip, &what);
        assert_continuous(&clip, &source, &written, &what);
    }
}

/// World positions computed independently with Python `bvhio` 1.5.4 (float32) by
/// `tools/fk_reference.py FILE --frames ... --joints ...` (see that script).
type Reference = &'static [(usize, &'static str, [f64; 3])];

const FK_BANDAI: Reference = &[
    (0, "Hips", [-0.8721364, 80.03672, -4.153324]),
    (0, "Spine", [-0.08635861, 95.45993, -7.173177]),
    (0, "Head", [0.03050812, 127.0169, -4.633001]),
    (0, "Hand_L", [32.05511, 79.49242, 6.615003]),
    (0, "Toes_R", [-9.98339, 4.36781, 1.840399]),
    (20, "Hips", [-1.845527, 92.70462, -1.912985]),
    (20, "Spine", [-1.453224, 108.4077, -2.846861]),
    (20, "Head", [-1.308037, 140.1542, -5.015302]),
    (20, "Hand_L", [30.02356, 161.1743, 5.094027]),
    (20, "Toes_R", [-10.05834, 4.328528, 1.707368]),
    (37, "Hips", [-0.9718333, 92.59073, -2.737803]),
    (37, "Spine", [-0.6157914, 108.2909, -3.73219]),
    (37, "Head", [-0.7917206, 140.1057, -4.109122]),
    (37, "Hand_L", [16.56792, 84.42924, 0.6206636]),
    (37, "Toes_R", [-10.20904, 4.248391, 1.729717]),
];

const FK_CMU: Reference = &[
    (0, "Hips", [5.23, 16.9002, -33.8986]),
    (0, "Head", [5.365625, 24.01135, -32.97147]),
    (0, "LThumb", [7.628881, 17.55466, -32.65511]),
    (0, "RightToe", [3.294339, 1.096787, -32.13793]),
    (500, "Hips", [7.5043, 15.543, -27.2503]),
    (500, "Head", [6.994043, 22.68863, -27.08384]),
    (500, "LThumb", [10.51778, 14.39784, -28.41507]),
    (500, "RightToe", [1.529006, 1.034124, -25.7916]),
    (993, "Hips", [2.2348, 16.0803, 11.9624]),
    (993, "Head", [1.676786, 23.203, 12.55542]),
    (993, "LThumb", [3.849433, 14.44777, 12.60394]),
    (993, "RightToe", [-4.509027, 1.191521, 13.33332]),
];

const FK_PYMO: Reference = &[
    (0, "Hips", [-6.511499, 35.5548, -163.016]),
    (0, "Head", [-6.659909, 57.73455, -161.0995]),
    (0, "LeftHand_End", [5.176718, 32.25101, -156.7076]),
    (0, "RightToeBase", [-17.25407, 3.610545, -158.5701]),
    (600, "Hips", [4.8234, 32.3332, 71.01651]),
    (600, "Head", [4.923121, 54.15782, 68.05166]),
    (600, "LeftHand_End", [-0.8786632, 31.00409, 80.97073]),
    (600, "RightToeBase", [15.031, 3.958865, 79.12196]),
    (1063, "Hips", [-17.597, 32.5155, -155.193]),
    (1063, "Head", [-17.83303, 54.39967, -151.3508]),
    (1063, "LeftHand_End", [-18.39729, 29.0839, -144.2418]),
    (1063, "RightToeBase", [-1.616538, 5.158632, -167.2055]),
];

const FK_MIXAMO: Reference = &[
    (0, "mixamorig:Hips", [-0.2399, 98.2948, -0.5223999]),
    (0, "mixamorig:HeadTop_End", [-1.379906, 175.94, 11.97704]),
    (
        0,
        "mixamorig:LeftHandIndex3",
        [26.17817, 70.06487, 3.279804],
    ),
    (
        0,
        "mixamorig:RightToeBase",
        [-4.155392, -8.583069e-06, 11.35964],
    ),
    (34, "mixamorig:Hips", [3.313, 97.40129, 92.438]),
    (34, "mixamorig:HeadTop_End", [19.78209, 173.9151, 85.5043]),
    (
        34,
        "mixamorig:LeftHandIndex3",
        [-9.034616, 70.36698, 56.91691],
    ),
    (34, "mixamorig:RightToeBase", [11.20961, 0.296793, 110.5215]),
    (68, "mixamorig:Hips", [0.2396, 98.2948, 0.5225983]),
    (68, "mixamorig:HeadTop_End", [1.38634, 175.94, -11.97623]),
    (
        68,
        "mixamorig:LeftHandIndex3",
        [-26.17649, 70.06486, -3.293991],
    ),
    (
        68,
        "mixamorig:RightToeBase",
        [4.161809, -1.049042e-05, -11.35717],
    ),
];

fn assert_fk_matches(path: &Path, reference: Reference) {
    let clip = read(path).unwrap_or_else(|e| panic!("{e}"));
    let world = fk::clip_world_positions(&clip);
    let n = clip.skeleton().len();
    for &(frame, name, expect) in reference {
        let j = clip.skeleton().find(name).unwrap();
        let got = world[frame * n + j];
        let expect = DVec3::from_array(expect);
        // bvhio computes in float32: allow its rounding, relative to the distance from the
        // origin.
        let tolerance = 1e-4 * (1.0 + expect.length());
        assert!(
            got.distance(expect) < tolerance,
            "{} frame {frame} {name}: {got} vs bvhio {expect}",
            path.display()
        );
    }
}

#[test]
fn forward_kinematics_matches_bvhio() {
    let Some(shared) = skip_unless(motionenc_testdata::shared_dir(), "fixtures") else {
        return;
    };
    let fixtures = shared.join("data/fixtures");
    assert_fk_matches(&fixtures.join("cmu131-bvh11/resources/131_01.bvh"), FK_CMU);
    assert_fk_matches(
        &fixtures.join("pymo/demos/data/AV_8Walk_Meredith_HVHA_Rep1.bvh"),
        FK_PYMO,
    );
    assert_fk_matches(
        &fixtures.join("bvhtoolbox-tests/test_freebvh.bvh"),
        FK_MIXAMO,
    );
    let bandai = motionenc_testdata::bandai_dir().expect("shared/ is present");
    assert_fk_matches(
        &bandai.join("dataset-2_raise-up-both-hands_active_001.bvh"),
        FK_BANDAI,
    );
}

// ---- Bad input: every case is a clear error at the right line, never a panic. ----

/// Parses `text` (labelled `bad.bvh`), expecting an error at `line`; returns what is wrong.
fn fails(text: impl AsRef<[u8]>, line: usize) -> BvhErrorKind {
    let err = parse(text.as_ref(), Some(Path::new("bad.bvh"))).expect_err("must fail");
    let shown = err.to_string();
    assert_eq!(err.line, line, "{shown}");
    assert!(shown.starts_with(&format!("bad.bvh:{line}: ")), "{shown}");
    assert!(!shown.contains('\n'), "{shown}");
    err.kind
}

/// BASE with `from` replaced by `to` (which must occur).
fn base_with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from}");
    BASE.replacen(from, to, 1)
}

#[test]
fn empty_file() {
    assert!(matches!(fails("", 1), BvhErrorKind::Empty));
    assert!(matches!(fails(" \r\n\n", 3), BvhErrorKind::Empty));
    assert!(matches!(
        fails("ROOT Hips\n", 1),
        BvhErrorKind::Unexpected { .. }
    ));
}

#[test]
fn truncated_hierarchy() {
    let cut = &BASE[..BASE.find("    End Site").unwrap()];
    match fails(cut, 10) {
        BvhErrorKind::MissingBrace { joint, opened } => {
            assert_eq!((joint.as_str(), opened), ("Spine", 6))
        }
        k => panic!("{k}"),
    }
    let cut = &BASE[..BASE.find("MOTION").unwrap()];
    assert!(matches!(fails(cut, 16), BvhErrorKind::Truncated { .. }));
    assert!(matches!(
        fails("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0", 4),
        BvhErrorKind::Truncated { .. }
    ));
    assert!(matches!(
        fails("HIERARCHY\nROOT\n{\n", 2),
        BvhErrorKind::MissingName("ROOT")
    ));
}

#[test]
fn truncated_motion() {
    let cut = &BASE[..BASE.find("Frame Time").unwrap()];
    assert!(matches!(fails(cut, 18), BvhErrorKind::Truncated { .. }));
    // Cut in the middle of the last row.
    let cut = &BASE[..BASE.len() - 8];
    assert!(matches!(
        fails(cut, 20),
        BvhErrorKind::RowLength {
            expected: 9,
            found: 6
        }
    ));
    // The last row missing entirely.
    let cut = &BASE[..BASE.rfind("1 91").unwrap()];
    assert!(matches!(
        fails(cut, 20),
        BvhErrorKind::TooFewRows {
            declared: 2,
            found: 1
        }
    ));
}

#[test]
fn missing_or_extra_brace() {
    let missing = base_with("    }\n  }\n}\n", "    }\n}\n");
    match fails(missing, 15) {
        BvhErrorKind::MissingBrace { joint, opened } => {
            assert_eq!((joint.as_str(), opened), ("Hips", 2))
        }
        k => panic!("{k}"),
    }
    let extra = base_with("}\nMOTION", "}\n}\nMOTION");
    assert!(matches!(fails(extra, 16), BvhErrorKind::ExtraBrace));
    // An extra `}` inside the hierarchy closes the root early; what follows is then misplaced.
    let early = base_with("    End Site", "  }\n  }\n    End Site");
    assert!(matches!(fails(early, 12), BvhErrorKind::Unexpected { .. }));
    let no_open = base_with("  JOINT Spine\n  {\n", "  JOINT Spine\n");
    assert!(matches!(fails(no_open, 7), BvhErrorKind::Unexpected { .. }));
}

#[test]
fn unknown_channel_names() {
    match fails(base_with("3 Zrotation Xrotation", "3 Zrotation Xrot"), 9) {
        BvhErrorKind::UnknownChannel(name) => assert_eq!(name, "Xrot"),
        k => panic!("{k}"),
    }
    // Channel names are case-sensitive, as files write them.
    assert!(matches!(
        fails(base_with("3 Zrotation", "3 zrotation"), 9),
        BvhErrorKind::UnknownChannel(_)
    ));
    assert!(matches!(
        fails(
            base_with(
                "3 Zrotation Xrotation Yrotation",
                "3 Zrotation Xrotation Zrotation"
            ),
            9
        ),
        BvhErrorKind::RepeatedChannel("Zrotation")
    ));
}

#[test]
fn channel_count_not_matching_names() {
    assert!(matches!(
        fails(base_with("CHANNELS 3", "CHANNELS 4"), 9),
        BvhErrorKind::ChannelCount {
            declared: 4,
            found: 3
        }
    ));
    assert!(matches!(
        fails(base_with("CHANNELS 3", "CHANNELS 2"), 9),
        BvhErrorKind::ChannelCount {
            declared: 2,
            found: 3
        }
    ));
    assert!(matches!(
        fails(base_with("CHANNELS 3", "CHANNELS three"), 9),
        BvhErrorKind::BadNumber { .. }
    ));
}

#[test]
fn rows_with_wrong_number_of_values() {
    assert!(matches!(
        fails(
            base_with("0 90 0 10 20 30 1 2 3", "0 90 0 10 20 30 1 2"),
            19
        ),
        BvhErrorKind::RowLength {
            expected: 9,
            found: 8
        }
    ));
    assert!(matches!(
        fails(
            base_with("1 91 0 11 21 31 2 3 4", "1 91 0 11 21 31 2 3 4 5"),
            20
        ),
        BvhErrorKind::RowLength {
            expected: 9,
            found: 10
        }
    ));
}

#[test]
fn non_numeric_and_non_finite_values() {
    match fails(base_with("1 91 0 11", "1 91 zero 11"), 20) {
        BvhErrorKind::BadNumber { found, .. } => assert_eq!(found, "zero"),
        k => panic!("{k}"),
    }
    for bad in ["nan", "NaN", "inf", "-inf", "infinity", "1e999"] {
        let kind = fails(base_with("0 90 0 10", &format!("0 90 {bad} 10")), 19);
        assert!(
            matches!(kind, BvhErrorKind::NotFinite { .. }),
            "{bad}: {kind}"
        );
    }
    assert!(matches!(
        fails(base_with("OFFSET 0 10 0", "OFFSET 0 nan 0"), 8),
        BvhErrorKind::NotFinite { .. }
    ));
    assert!(matches!(
        fails(base_with("OFFSET 0 10 0", "OFFSET 0 1O 0"), 8),
        BvhErrorKind::BadNumber { .. }
    ));
}

#[test]
fn frames_larger_or_smaller_than_the_rows() {
    // Fewer rows than declared is an error (a truncated file), at the line after the last.
    assert!(matches!(
        fails(base_with("Frames: 2", "Frames: 3"), 21),
        BvhErrorKind::TooFewRows {
            declared: 3,
            found: 2
        }
    ));
    // Trailing rows beyond `Frames:` are an error too, at the first extra row.
    assert!(matches!(
        fails(base_with("Frames: 2", "Frames: 1"), 20),
        BvhErrorKind::TooManyRows { declared: 1 }
    ));
    assert!(matches!(
        fails(base_with("Frames: 2", "Frames: 0"), 17),
        BvhErrorKind::NoFrames
    ));
    for bad in ["-1", "2.5", "1e30", "two"] {
        let kind = fails(base_with("Frames: 2", &format!("Frames: {bad}")), 17);
        assert!(
            matches!(kind, BvhErrorKind::BadNumber { .. }),
            "{bad}: {kind}"
        );
    }
}

#[test]
fn absurd_frame_count_allocates_nothing_from_it() {
    // Reserving 99999999999 frames x 2 joints of rotations would abort the process; the
    // reader reserves only what the remaining text can hold, then finds the rows missing.
    assert!(matches!(
        fails(base_with("Frames: 2", "Frames: 99999999999"), 21),
        BvhErrorKind::TooFewRows {
            declared: 99_999_999_999,
            found: 2
        }
    ));
    assert!(matches!(
        fails(base_with("Frames: 2", "Frames: 18446744073709551615"), 21),
        BvhErrorKind::TooFewRows { .. }
    ));
}

#[test]
fn bad_frame_time() {
    for bad in ["0", "-0.04", "nan", "inf", "fast", "0.0"] {
        let kind = fails(
            base_with("Frame Time: 0.04", &format!("Frame Time: {bad}")),
            18,
        );
        assert!(
            matches!(kind, BvhErrorKind::BadFrameTime(_)),
            "{bad}: {kind}"
        );
    }
}

#[test]
fn duplicate_joint_names() {
    match fails(base_with("JOINT Spine", "JOINT Hips"), 6) {
        BvhErrorKind::DuplicateJoint { name, first } => {
            assert_eq!((name.as_str(), first), ("Hips", 2))
        }
        k => panic!("{k}"),
    }
}

#[test]
fn non_utf8_text() {
    let mut bytes = BASE.as_bytes().to_vec();
    let at = BASE.find("Spine").unwrap() + 2;
    bytes[at] = 0xff;
    assert!(matches!(
        fails(&bytes, 6),
        BvhErrorKind::NotUtf8 { byte: 0xff }
    ));
}

#[test]
fn read_reports_a_missing_file() {
    let err = read("/nonexistent/clip.bvh").unwrap_err();
    assert!(matches!(err.kind, BvhErrorKind::Io(_)));
    assert!(
        err.to_string()
            .starts_with("/nonexistent/clip.bvh: cannot read"),
        "{err}"
    );
}

/// A chain of `depth` joints, each one unit above its parent, turning 1 degree about Z.
fn deep_chain(depth: usize, closed: bool) -> String {
    let mut text = String::from("HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n");
    for i in 1..depth {
        text += &format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n");
    }
    if closed {
        text += &"}\n".repeat(depth);
        text += "MOTION\nFrames: 1\nFrame Time: 0.1\n";
        text += &"0.001 ".repeat(depth);
        text += "\n";
    }
    text
}

#[test]
fn nesting_100000_levels_deep() {
    let depth = 100_000;
    let clip = parse_str(&deep_chain(depth, true), None).unwrap();
    assert_eq!(clip.skeleton().len(), depth);
    assert_eq!(clip.skeleton().joints()[depth - 1].parent, Some(depth - 2));
    let tip = fk::clip_world_positions(&clip)[depth - 1];
    // Joint i's unit bone is turned by the i joints above it, 0.001 degrees each: the tip is
    // the sum of those turned bones (an arc of 100 degrees in all).
    let expect: DVec3 = (1..depth)
        .map(|i| {
            let a = (i as f64 * 0.001).to_radians();
            DVec3::new(-a.sin(), a.cos(), 0.0)
        })
        .sum();
    assert!(
        tip.distance(expect) < 1e-6 * depth as f64,
        "{tip} vs {expect}"
    );
    let written = text_of(&clip);
    let back = parse_str(&written, None).unwrap();
    assert_eq!(back.skeleton(), clip.skeleton());
    // Unclosed, it is an error, not a stack overflow.
    match fails(deep_chain(depth, false), 4 * depth + 2) {
        BvhErrorKind::MissingBrace { joint, .. } => assert_eq!(joint, format!("j{}", depth - 1)),
        k => panic!("{k}"),
    }
}

#[test]
fn several_roots_and_joints_without_channels() {
    let text = "HIERARCHY\nROOT a\n{\n OFFSET 1 2 3\n CHANNELS 3 Xrotation Yrotation Zrotation\n JOINT fixed\n {\n  OFFSET 0 1 0\n }\n}\nROOT b\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n End Site\n {\n  OFFSET 0 0 1\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n10 20 30 4 5 6\n11 21 31 7 8 9\n";
    let clip = parse_str(text, None).unwrap();
    let s = clip.skeleton();
    assert_eq!(s.len(), 3);
    assert_eq!(s.joints()[2].parent, None);
    assert_eq!(s.joints()[1].channels, vec![]);
    assert_eq!(clip.translations(1)[2], DVec3::new(7.0, 8.0, 9.0));
    assert_eq!(clip.translations(1)[1], DVec3::new(0.0, 1.0, 0.0));
    let written = assert_round_trip(&clip, "two roots");
    assert_eq!(written.matches("ROOT").count(), 2);
}
