//! The WGSL pieces the passes are assembled from, each with what it needs: the pieces it builds on
//! (`requires`, included before it, each once) and the names the including shader must define (`needs`: a
//! binding, or a function such as a walk's `boundary`). [`assemble`] resolves a pass's pieces in
//! dependency order and fails, naming the piece and the name, where a need is not met; so no shader
//! depends on a hand-set concatenation order or on a contract written only in a comment.
//!
//! Every shader starts with [`PRELUDE`]: the generated `FrameUniforms` declaration, `shared.wgsl` and
//! `light_kind.wgsl`.

use std::borrow::Cow;

use anyhow::{bail, Result};

use super::layout::ShaderStruct;

/// One piece of WGSL.
pub struct Piece {
    /// Its name in errors (its file, or what generates it).
    pub name: &'static str,
    /// Its source (a file's text, or generated from Rust declarations).
    pub source: fn() -> Cow<'static, str>,
    /// The pieces it builds on, included before it.
    pub requires: &'static [&'static Piece],
    /// Names the shader that includes it must define (bindings, types, functions).
    pub needs: &'static [&'static str],
}

macro_rules! file_piece {
    ($(#[$meta:meta])* $name:ident = $file:literal, requires [$($req:expr),* $(,)?], needs [$($need:literal),* $(,)?]) => {
        $(#[$meta])*
        pub static $name: Piece = Piece {
            name: $file,
            source: || std::borrow::Cow::Borrowed(include_str!($file)),
            requires: &[$(&$req),*],
            needs: &[$($need),*],
        };
    };
}

pub(crate) use file_piece;

/// The generated declaration of the per-frame uniforms.
pub static FRAME_UNIFORMS: Piece = Piece {
    name: "FrameUniforms (gpu/uniforms.rs)",
    source: || Cow::Owned(super::uniforms::FrameUniforms::wgsl()),
    requires: &[],
    needs: &[],
};
file_piece!(
    /// The math every pass shares.
    SHARED = "shared.wgsl", requires [FRAME_UNIFORMS], needs []
);
file_piece!(
    /// What depends on the light's kind.
    LIGHT_KIND = "light_kind.wgsl", requires [SHARED], needs []
);
/// What every shader starts with.
pub static PRELUDE: Piece =
    Piece { name: "prelude", source: || Cow::Borrowed(""), requires: &[&LIGHT_KIND], needs: &[] };

file_piece!(
    /// The traditional march, shared by the traditional pass and the spoke methods' fallback.
    MARCH = "march.wgsl", requires [PRELUDE], needs ["frame", "front_map", "front_sampler"]
);
file_piece!(
    /// The filtered shadow test of a point (surfaces and the froxels' medium).
    SHADOW_PCF = "shadow_pcf.wgsl", requires [PRELUDE], needs ["frame", "front_map"]
);
file_piece!(
    /// One texel of the radial shadow map.
    RADIAL_TEXEL = "radial_texel.wgsl", requires [PRELUDE], needs ["frame", "front_map", "back_map"]
);
file_piece!(
    /// One shadow segment in the segment buffer.
    SEGMENT = "segment.wgsl", requires [PRELUDE], needs ["segments"]
);
/// The tabulated tail of the in-scatter, with the table's dimensions from [`crate::airlight`].
pub static AIRLIGHT: Piece = Piece {
    name: "airlight.wgsl",
    source: || {
        use crate::airlight::{AIRLIGHT_COLUMNS, AIRLIGHT_HALF, AIRLIGHT_ROWS};
        Cow::Owned(format!(
            "const AIRLIGHT_HALF: u32 = {AIRLIGHT_HALF}u;\nconst AIRLIGHT_COLUMNS: u32 = {AIRLIGHT_COLUMNS}u;\n\
             const AIRLIGHT_ROWS: u32 = {AIRLIGHT_ROWS}u;\n{}",
            include_str!("airlight.wgsl")
        ))
    },
    requires: &[&PRELUDE],
    needs: &["airlight"],
};
file_piece!(
    /// A soft spot cone's band integrals.
    SPOT_CONE = "spot_cone.wgsl", requires [AIRLIGHT], needs []
);
file_piece!(
    /// What a walk along a spoke accumulates.
    LIT_RANGES = "lit_ranges.wgsl", requires [PRELUDE], needs ["boundary", "WalkContext"]
);
file_piece!(
    /// The segment walk (Algorithm 1).
    WALK = "walk.wgsl", requires [LIT_RANGES, SEGMENT], needs ["boundary", "WalkContext"]
);
file_piece!(
    /// How the min-max trees lie in their buffer.
    TREE_LAYOUT = "tree_layout.wgsl", requires [PRELUDE], needs []
);
file_piece!(
    /// The radial method's shadow data for the spoke walks: its bindings (group 1) and `walk_spoke`.
    SPOKE_SEGMENTS = "spoke_segments.wgsl", requires [WALK], needs []
);
file_piece!(
    /// One ray's spoke walk; its shadow data's piece ([`super::spoke_data::SpokeDataPass::walk_piece`]) is
    /// included beside it.
    SPOKE_INSCATTER = "spoke_inscatter.wgsl", requires [AIRLIGHT, SPOT_CONE, LIT_RANGES], needs ["walk_spoke", "spoke_walkable"]
);
file_piece!(
    /// The spoke methods' per-pixel pass: every pixel's walk, and its statistics.
    SPOKE_PIXELS = "spoke_pixels.wgsl", requires [SPOKE_INSCATTER], needs ["store_inscatter"]
);
file_piece!(
    /// How a pass stores a pixel's in-scatter: into its in-scatter target ([`writer_source`]).
    INSCATTER_STORE = "inscatter_store.wgsl", requires [PRELUDE], needs ["inscatter_out"]
);
file_piece!(
    /// How a pass stores a pixel's in-scatter where the frame folds the composite
    /// ([`super::FrameTargets::Shown`]): the displayed texel ([`writer_source`]).
    COMPOSITE_FOLD = "composite_fold.wgsl", requires [PRELUDE], needs []
);
file_piece!(
    /// Epipolar sampling's pure functions.
    EPIPOLAR_MATH = "epipolar_math.wgsl", requires [PRELUDE], needs []
);
/// The generated declarations of epipolar sampling's uniform block and slice lines.
pub static EPIPOLAR_STRUCTS: Piece = Piece {
    name: "EpipolarParams, SliceLine (gpu/epipolar_sampling.rs, epipolar_sampling.rs)",
    source: || {
        Cow::Owned(super::epipolar_sampling::EpipolarParams::wgsl() + &crate::epipolar_sampling::SliceLine::wgsl())
    },
    requires: &[],
    needs: &[],
};
file_piece!(
    /// Epipolar sampling: the walk at the samples, the interpolation and the direct pixels.
    EPIPOLAR_SAMPLING = "epipolar_sampling.wgsl",
    requires [EPIPOLAR_STRUCTS, EPIPOLAR_MATH, SPOKE_INSCATTER],
    needs ["store_inscatter"]
);

/// The froxel grid's pure functions, with the depth scale from [`crate::froxel`].
pub static FROXEL_MATH: Piece = Piece {
    name: "froxel_math.wgsl",
    source: || {
        Cow::Owned(format!(
            "const FROXEL_DEPTH_SCALE: f32 = {:?};\n{}",
            crate::froxel::FROXEL_DEPTH_SCALE,
            include_str!("froxel_math.wgsl")
        ))
    },
    requires: &[&PRELUDE],
    needs: &[],
};
/// The generated declaration of the froxel pass's uniform block.
pub static FROXEL_STRUCTS: Piece = Piece {
    name: "FroxelParams (gpu/froxel.rs)",
    source: || Cow::Owned(super::froxel::FroxelParams::wgsl()),
    requires: &[],
    needs: &[],
};
file_piece!(
    /// The froxel method's three passes.
    FROXEL = "froxel.wgsl", requires [FROXEL_STRUCTS, FROXEL_MATH, SHADOW_PCF], needs ["store_inscatter"]
);

/// The passes' own files, which nothing includes.
macro_rules! pass_pieces {
    ($($name:ident = $file:literal, requires [$($req:expr),*], needs [$($need:literal),*]);+ $(;)?) => {
        $(file_piece!(
            #[doc = concat!("The pass `", $file, "`.")]
            $name = $file, requires [$($req),*], needs [$($need),*]
        );)+
    };
}
pass_pieces! {
    ACCUMULATE = "accumulate.wgsl", requires [PRELUDE], needs [];
    CAMERA = "camera.wgsl", requires [SHADOW_PCF], needs [];
    COMPOSITE = "composite.wgsl", requires [PRELUDE], needs [];
    DEPTH_TO_DISTANCE = "depth_to_distance.wgsl", requires [PRELUDE], needs [];
    FALLBACK_MARCH = "fallback_march.wgsl", requires [MARCH], needs ["store_inscatter"];
    LIGHT_DEPTH = "light_depth.wgsl", requires [PRELUDE], needs [];
    RADIAL_MAP = "radial_map.wgsl", requires [RADIAL_TEXEL, TREE_LAYOUT], needs [];
    SEGMENTS = "segments.wgsl", requires [RADIAL_TEXEL, SEGMENT], needs [];
    TRADITIONAL = "traditional.wgsl", requires [MARCH], needs ["store_inscatter"];
}

/// Every piece but those of a spoke data's own module ([`crate::spokes::SpokeDataKind::wgsl_pieces`]), so
/// that a test can check that each WGSL file of `gpu/` is one.
pub static ALL: &[&Piece] = &[
    &FRAME_UNIFORMS,
    &SHARED,
    &LIGHT_KIND,
    &PRELUDE,
    &MARCH,
    &SHADOW_PCF,
    &RADIAL_TEXEL,
    &SEGMENT,
    &AIRLIGHT,
    &SPOT_CONE,
    &LIT_RANGES,
    &WALK,
    &TREE_LAYOUT,
    &SPOKE_SEGMENTS,
    &SPOKE_INSCATTER,
    &SPOKE_PIXELS,
    &INSCATTER_STORE,
    &COMPOSITE_FOLD,
    &EPIPOLAR_MATH,
    &EPIPOLAR_STRUCTS,
    &EPIPOLAR_SAMPLING,
    &FROXEL_MATH,
    &FROXEL_STRUCTS,
    &FROXEL,
    &ACCUMULATE,
    &CAMERA,
    &COMPOSITE,
    &DEPTH_TO_DISTANCE,
    &FALLBACK_MARCH,
    &LIGHT_DEPTH,
    &RADIAL_MAP,
    &SEGMENTS,
    &TRADITIONAL,
];

/// The source of a shader made of `roots` and what they require, each piece once and after what it
/// requires; `extra` (a test's entry point, say) comes last. Fails where a piece's need is not defined. (A
/// source that does not parse is reported, with its location, when its module is created.)
pub fn assemble(roots: &[&'static Piece], extra: &str) -> Result<String> {
    fn visit(piece: &'static Piece, seen: &mut Vec<*const Piece>, order: &mut Vec<&'static Piece>) {
        if seen.contains(&(piece as *const Piece)) {
            return;
        }
        seen.push(piece);
        for &r in piece.requires {
            visit(r, seen, order);
        }
        order.push(piece);
    }
    let (mut seen, mut order) = (Vec::new(), Vec::new());
    visit(&PRELUDE, &mut seen, &mut order);
    for &root in roots {
        visit(root, &mut seen, &mut order);
    }
    let mut source = String::new();
    for piece in &order {
        source.push_str(&(piece.source)());
        source.push('\n');
    }
    source.push_str(extra);
    for piece in &order {
        if let Some(missing) = piece.needs.iter().find(|n| !defines(&source, n)) {
            bail!("{} needs `{missing}`, which the shader that includes it does not define", piece.name);
        }
    }
    Ok(source)
}

/// Whether `source` declares `name` at module scope (an unindented line): a function, struct, alias,
/// constant, override or variable, after any attributes (`@group(0) @binding(1) var<...> name`). A textual
/// test, so that it also works on a source that does not parse for want of the name.
fn defines(source: &str, name: &str) -> bool {
    let ident = |s: &str| -> String { s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect() };
    source.lines().filter(|l| !l.starts_with(char::is_whitespace)).any(|line| {
        // Skip the attributes: `@name` or `@name(...)`.
        let mut rest = line.trim_start();
        while let Some(after) = rest.strip_prefix('@') {
            let after = after.trim_start_matches(|c: char| c.is_alphanumeric() || c == '_');
            rest = match after.strip_prefix('(') {
                Some(args) => args.split_once(')').map_or("", |(_, r)| r),
                None => after,
            }
            .trim_start();
        }
        let keyword = ident(rest);
        if !matches!(keyword.as_str(), "fn" | "struct" | "alias" | "const" | "override" | "var") {
            return false;
        }
        let mut after = rest[keyword.len()..].trim_start();
        if let Some(space) = after.strip_prefix('<') {
            after = space.split_once('>').map_or("", |(_, r)| r).trim_start();
        }
        ident(after) == name
    })
}

/// The source of a pass that writes a pixel's in-scatter (`store_inscatter`): `roots` and the store that
/// `targets` ask for, [`INSCATTER_STORE`] or, where the frame folds the composite, [`COMPOSITE_FOLD`] with
/// its bindings in group `fold_group` (the pass's last), in the targets' formats ([`for_targets`]).
pub fn writer_source(roots: &[&'static Piece], targets: super::FrameTargets, fold_group: u32) -> Result<String> {
    let store: &'static Piece = if targets.folds_composite() { &COMPOSITE_FOLD } else { &INSCATTER_STORE };
    let source = assemble(&[roots, &[store]].concat(), "")?;
    Ok(for_targets(source.replace("@group(FOLD_GROUP)", &format!("@group({fold_group})")), targets))
}

/// The render-target writes of an assembled shader in the format of `targets`: every
/// `texture_storage_2d<rgba32float, write>` is a render target (the surface light, the in-scatter, a sum
/// or the combined image), and `HALF_TARGETS` (shared.wgsl) rounds what is stored to halves.
pub fn for_targets(source: String, targets: super::FrameTargets) -> String {
    const FULL: &str = "texture_storage_2d<rgba32float, write>";
    match targets.format() {
        wgpu::TextureFormat::Rgba32Float => source,
        wgpu::TextureFormat::Rgba16Float => source
            .replace(FULL, "texture_storage_2d<rgba16float, write>")
            .replace("const HALF_TARGETS: bool = false;", "const HALF_TARGETS: bool = true;"),
        other => unreachable!("no target format {other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_come_once_after_what_they_require() {
        let source = assemble(&[&WALK, &SEGMENT, &LIT_RANGES], "struct WalkContext { x: f32, }\nvar<private> segments: array<f32, 4>;\nfn boundary(ctx: WalkContext, u: f32) -> vec3<f32> { return vec3<f32>(u); }").unwrap();
        let at = |needle: &str| source.find(needle).unwrap_or_else(|| panic!("{needle} missing"));
        assert!(
            at("struct FrameUniforms") < at("fn phase_hg") && at("fn phase_hg") < at("fn light_lit_from_near_face")
        );
        assert!(at("struct Walk {") < at("fn segment_end("));
        assert_eq!(source.matches("struct Segment {").count(), 1, "a piece required twice is included once");
    }

    #[test]
    fn every_wgsl_file_is_a_piece() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/gpu");
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .expect("src/gpu")
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.ends_with(".wgsl"))
            .collect();
        files.sort();
        let own = crate::method::SpokeData::ALL.into_iter().flat_map(|d| d.kind().wgsl_pieces().iter());
        let pieces: Vec<&str> = ALL.iter().chain(own).map(|p| p.name).collect();
        let missing: Vec<&String> = files.iter().filter(|f| !pieces.contains(&f.as_str())).collect();
        assert!(missing.is_empty(), "WGSL files that are no piece of gpu::wgsl: {missing:?}");
    }

    #[test]
    fn an_unmet_need_names_the_piece_and_the_name() {
        let e = assemble(&[&WALK], "var<private> segments: array<f32, 4>;").unwrap_err().to_string();
        assert!(e.contains("lit_ranges.wgsl needs `boundary`"), "{e}");
        // A binding after its attributes counts; a local (indented) does not.
        let radial = "@group(0) @binding(1) var front_map: texture_2d<f32>;\n@group(0) @binding(2) var back_map: texture_2d<f32>;";
        let e = assemble(&[&RADIAL_TEXEL], radial).unwrap_err().to_string();
        assert!(e.contains("radial_texel.wgsl needs `frame`"), "{e}");
        let with_frame = format!("@group(0) @binding(0) var<uniform> frame: FrameUniforms;\n{radial}");
        assemble(&[&RADIAL_TEXEL], &with_frame).expect("every need met");
        let local = format!("fn f() {{\n    var frame = 1.0;\n}}\n{radial}");
        assert!(assemble(&[&RADIAL_TEXEL], &local).is_err(), "a local is no module-scope definition");
    }
}
