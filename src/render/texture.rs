//! Textures the pipelines fill from the CPU every frame: one helper gives them their storage.

use gl::types::GLuint;

/// How a texture is sampled between texels.
#[derive(Clone, Copy)]
pub enum Filter {
    /// Bilinear between texel centres (a field sampled anywhere).
    Linear,
    /// The nearest texel (read with `texelFetch`, which ignores filtering).
    Nearest,
}

/// Give `texture` storage for `size` texels of `format`, uploaded later as `layout` of `kind`
/// (`gl::FLOAT`, `gl::UNSIGNED_BYTE`): one level and no mipmaps (so it is complete without
/// them), clamped at the edges, filtered by `filter`. Leaves it bound to `TEXTURE_2D`.
pub fn allocate(
    texture: GLuint,
    format: u32,
    layout: u32,
    kind: u32,
    size: (u32, u32),
    filter: Filter,
) {
    let f = match filter {
        Filter::Linear => gl::LINEAR,
        Filter::Nearest => gl::NEAREST,
    };
    unsafe {
        gl::BindTexture(gl::TEXTURE_2D, texture);
        gl::TexImage2D(
            gl::TEXTURE_2D,
            0,
            format as i32,
            size.0 as i32,
            size.1 as i32,
            0,
            layout,
            kind,
            std::ptr::null(),
        );
        for (k, v) in [
            (gl::TEXTURE_MIN_FILTER, f),
            (gl::TEXTURE_MAG_FILTER, f),
            (gl::TEXTURE_WRAP_S, gl::CLAMP_TO_EDGE),
            (gl::TEXTURE_WRAP_T, gl::CLAMP_TO_EDGE),
        ] {
            gl::TexParameteri(gl::TEXTURE_2D, k, v as i32);
        }
        gl::TexParameteri(gl::TEXTURE_2D, gl::TEXTURE_MAX_LEVEL, 0);
    }
}
