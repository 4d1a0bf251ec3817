//! WGSL struct layouts from one Rust declaration. `shader_struct!` declares a struct once, in Rust: it
//! yields the Rust struct (plain fields, no padding), the WGSL declaration that the shaders include
//! ([`ShaderStruct::wgsl`]), and the bytes to upload ([`ShaderStruct::to_bytes`]), laid out by WGSL's
//! alignment and size rules, so no hand-written padding field remains on either side. A test checks the
//! offsets computed here against naga's layouter for every such struct
//! (`generated_declarations_match_naga_layouts`).

/// A value of a WGSL type of known alignment and size (WGSL's memory layout rules, which the uniform
/// and storage address spaces share for the types used here).
pub trait ShaderType: Copy {
    /// The WGSL type.
    const WGSL: &'static str;
    /// `AlignOf` in WGSL.
    const ALIGN: usize;
    /// `SizeOf` in WGSL.
    const SIZE: usize;
    /// Writes the value's `SIZE` bytes (little-endian) into `out`.
    fn write(&self, out: &mut [u8]);
}

fn write_words(words: &[u32], out: &mut [u8]) {
    for (chunk, w) in out.chunks_exact_mut(4).zip(words) {
        chunk.copy_from_slice(&w.to_le_bytes());
    }
}

macro_rules! float_vectors {
    ($($ty:ty => ($wgsl:literal, $align:literal, $size:literal)),+ $(,)?) => {$(
        impl ShaderType for $ty {
            const WGSL: &'static str = $wgsl;
            const ALIGN: usize = $align;
            const SIZE: usize = $size;
            fn write(&self, out: &mut [u8]) {
                let words: Vec<u32> = self.iter().map(|f| f.to_bits()).collect();
                write_words(&words, out);
            }
        }
    )+};
}

float_vectors! {
    [f32; 2] => ("vec2<f32>", 8, 8),
    [f32; 3] => ("vec3<f32>", 16, 12),
    [f32; 4] => ("vec4<f32>", 16, 16),
}

impl ShaderType for f32 {
    const WGSL: &'static str = "f32";
    const ALIGN: usize = 4;
    const SIZE: usize = 4;
    fn write(&self, out: &mut [u8]) {
        write_words(&[self.to_bits()], out);
    }
}

impl ShaderType for u32 {
    const WGSL: &'static str = "u32";
    const ALIGN: usize = 4;
    const SIZE: usize = 4;
    fn write(&self, out: &mut [u8]) {
        write_words(&[*self], out);
    }
}

impl ShaderType for [[f32; 4]; 4] {
    const WGSL: &'static str = "mat4x4<f32>";
    const ALIGN: usize = 16;
    const SIZE: usize = 64;
    fn write(&self, out: &mut [u8]) {
        let words: Vec<u32> = self.iter().flatten().map(|f| f.to_bits()).collect();
        write_words(&words, out);
    }
}

/// `n` rounded up to a multiple of `align`.
pub const fn round_up(n: usize, align: usize) -> usize {
    n.div_ceil(align) * align
}

/// The offsets of members of `(align, size)` in order, and the struct's size and alignment, by WGSL's
/// rules: each member at the next multiple of its alignment, the struct's size rounded up to its largest
/// alignment.
pub fn member_offsets(members: &[(usize, usize)]) -> (Vec<usize>, usize, usize) {
    let (mut offsets, mut end, mut align) = (Vec::with_capacity(members.len()), 0, 1);
    for &(a, size) in members {
        let offset = round_up(end, a);
        offsets.push(offset);
        end = offset + size;
        align = align.max(a);
    }
    (offsets, round_up(end, align), align)
}

/// A struct declared by `shader_struct!`.
pub trait ShaderStruct: Copy {
    /// The struct's WGSL name.
    const NAME: &'static str;
    /// Each member's name and WGSL type, in order.
    const MEMBERS: &'static [(&'static str, &'static str)];
    /// Each member's `(align, size)`, in order.
    const LAYOUT: &'static [(usize, usize)];
    /// Writes each member at its offset of `out` (the struct's size; padding untouched).
    fn write_members(&self, out: &mut [u8], offsets: &[usize]);

    /// The struct's size in WGSL (`SizeOf`).
    fn size() -> usize {
        member_offsets(Self::LAYOUT).1
    }

    /// The stride of an array of it (its size rounded up to its alignment: the size already is).
    fn stride() -> usize {
        let (_, size, align) = member_offsets(Self::LAYOUT);
        round_up(size, align)
    }

    /// The WGSL declaration the shaders include.
    fn wgsl() -> String {
        let mut s = format!("struct {} {{\n", Self::NAME);
        for (name, ty) in Self::MEMBERS {
            s += &format!("    {name}: {ty},\n");
        }
        s + "}\n"
    }

    /// The bytes to upload: each member at its WGSL offset, zeros between.
    fn to_bytes(&self) -> Vec<u8> {
        let (offsets, size, _) = member_offsets(Self::LAYOUT);
        let mut out = vec![0u8; size];
        self.write_members(&mut out, &offsets);
        out
    }

    /// The bytes of an array of them (a storage buffer's `array<T>`).
    fn slice_bytes(items: &[Self]) -> Vec<u8> {
        let (offsets, _, _) = member_offsets(Self::LAYOUT);
        let stride = Self::stride();
        let mut out = vec![0u8; stride * items.len()];
        for (item, chunk) in items.iter().zip(out.chunks_exact_mut(stride)) {
            item.write_members(chunk, &offsets);
        }
        out
    }
}

/// Declares a struct shared with WGSL once: the Rust struct, and its [`ShaderStruct`] implementation
/// (the WGSL declaration and the upload bytes, laid out by WGSL's rules).
macro_rules! shader_struct {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $($(#[$field_meta:meta])* $field_vis:vis $field:ident : $ty:ty),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        $vis struct $name {
            $($(#[$field_meta])* $field_vis $field: $ty),+
        }

        impl $crate::gpu::layout::ShaderStruct for $name {
            const NAME: &'static str = stringify!($name);
            const MEMBERS: &'static [(&'static str, &'static str)] =
                &[$((stringify!($field), <$ty as $crate::gpu::layout::ShaderType>::WGSL)),+];
            const LAYOUT: &'static [(usize, usize)] = &[$((
                <$ty as $crate::gpu::layout::ShaderType>::ALIGN,
                <$ty as $crate::gpu::layout::ShaderType>::SIZE,
            )),+];
            fn write_members(&self, out: &mut [u8], offsets: &[usize]) {
                let mut offsets = offsets.iter();
                $(
                    let at = *offsets.next().expect("an offset per member");
                    let size = <$ty as $crate::gpu::layout::ShaderType>::SIZE;
                    $crate::gpu::layout::ShaderType::write(&self.$field, &mut out[at..at + size]);
                )+
            }
        }
    };
}
pub(crate) use shader_struct;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn members_follow_wgsl_alignment() {
        // vec3 then f32 share 16 bytes; a vec2 after a u32 moves to the next multiple of 8.
        let (offsets, size, align) = member_offsets(&[(16, 12), (4, 4), (4, 4), (8, 8), (16, 64)]);
        assert_eq!(offsets, [0, 12, 16, 24, 32]);
        assert_eq!((size, align), (96, 16));
        let (offsets, size, _) = member_offsets(&[(8, 8), (8, 8), (4, 4)]);
        assert_eq!((offsets, size), (vec![0, 8, 16], 24));
    }

    /// Every struct shared with WGSL: naga's layouter places each member of the generated declaration at
    /// the offset the upload bytes use, and gives the same size.
    #[test]
    fn generated_declarations_match_naga_layouts() {
        fn check<T: ShaderStruct>() {
            let source = T::wgsl();
            let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{source}: {e}"));
            let mut layouter = naga::proc::Layouter::default();
            layouter.update(module.to_ctx()).expect("the struct lays out");
            let (_, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(T::NAME)).expect("the struct");
            let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("{}: not a struct", T::NAME) };
            let (offsets, size, _) = member_offsets(T::LAYOUT);
            assert_eq!(*span as usize, size, "{}: size", T::NAME);
            assert_eq!(members.len(), T::MEMBERS.len(), "{}: members", T::NAME);
            for ((member, (name, _)), offset) in members.iter().zip(T::MEMBERS).zip(offsets) {
                assert_eq!(member.name.as_deref(), Some(*name), "{}", T::NAME);
                assert_eq!(member.offset as usize, offset, "{}.{name}: offset", T::NAME);
            }
            // The upload is the struct's size, and each member's bytes land at its offset.
        }
        check::<crate::gpu::uniforms::FrameUniforms>();
        check::<crate::gpu::epipolar_sampling::EpipolarParams>();
        check::<crate::epipolar_sampling::SliceLine>();
    }

    /// The upload bytes hold each member's value at its offset and zeros between.
    #[test]
    fn upload_bytes_hold_each_member_at_its_offset() {
        let line = crate::epipolar_sampling::SliceLine { start: [1.0, 2.0], end: [3.0, 4.0], samples: 7 };
        let bytes = crate::epipolar_sampling::SliceLine::slice_bytes(&[line, line]);
        assert_eq!(bytes.len(), 48, "two 24-byte lines");
        let word = |i: usize| u32::from_le_bytes(bytes[4 * i..4 * i + 4].try_into().unwrap());
        assert_eq!([word(0), word(3), word(4), word(5)], [1f32.to_bits(), 4f32.to_bits(), 7, 0]);
        assert_eq!(word(6), 1f32.to_bits(), "the second line starts at the stride");
    }
}
