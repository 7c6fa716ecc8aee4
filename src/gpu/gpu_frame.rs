//! Frames that already live on the GPU (the embedding path) and the textures results land in.
//!
//! Required formats and usages:
//! - `left`: a single-sampled 2-D texture of a float-sampled, non-sRGB colour format
//!   ([`LEFT_FORMATS`] lists the usual ones) with `TEXTURE_BINDING`, holding RGB code values in
//!   `[0, 1]`. sRGB formats are refused: sampling one hands the shader linearised values, not
//!   the code values the network was trained on. A host whose frames are `Rgba8UnormSrgb` creates
//!   the texture with `view_formats: &[Rgba8Unorm]` and passes an `Rgba8Unorm` view of it.
//! - `disparity` and `depth`: both `R32Float` textures with `TEXTURE_BINDING`, or both f32
//!   storage buffers (`STORAGE`) of `width·height` row-major values.
//! - Outputs: [`RefinedTextures`], `R32Float`, `TEXTURE_BINDING | STORAGE_BINDING | COPY_SRC`,
//!   owned by the Refiner and valid until the frame size changes. R32Float is not filterable:
//!   sample it with `textureLoad` or a non-filtering sampler.

use crate::frame::{DepthKind, Size};
use crate::{Error, Result};

/// A single-channel f32 map on the GPU.
#[derive(Clone, Copy, Debug)]
pub enum GpuMap<'a> {
    /// An `R32Float` texture of the frame's size.
    Texture(&'a wgpu::TextureView),
    /// An f32 storage buffer with at least `width·height` values, row-major.
    Buffer(&'a wgpu::Buffer),
}

/// One frame whose inputs are GPU resources owned by the caller.
///
/// Required formats and usages:
/// - `left`: a single-sampled 2-D texture of a float-sampled, non-sRGB colour format
///   ([`LEFT_FORMATS`] lists the usual ones) with `TEXTURE_BINDING`, holding RGB code values in
///   `[0, 1]`. sRGB formats are refused: sampling one hands the shader linearised values, not
///   the code values the network was trained on. A host whose frames are `Rgba8UnormSrgb` creates
///   the texture with `view_formats: &[Rgba8Unorm]` and passes an `Rgba8Unorm` view of it.
/// - `disparity` and `depth`: both `R32Float` textures with `TEXTURE_BINDING`, or both f32
///   storage buffers (`STORAGE`) of `width·height` row-major values.
/// - Outputs: [`RefinedTextures`], `R32Float`, `TEXTURE_BINDING | STORAGE_BINDING | COPY_SRC`,
///   owned by the Refiner and valid until the frame size changes. R32Float is not filterable:
///   sample it with `textureLoad` or a non-filtering sampler.
#[derive(Clone, Copy, Debug)]
pub struct GpuFrame<'a> {
    /// Columns (as wgpu sizes textures).
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// The left image.
    pub left: &'a wgpu::TextureView,
    /// Coarse disparity in pixels.
    pub disparity: GpuMap<'a>,
    /// Monocular depth or inverse depth.
    pub depth: GpuMap<'a>,
    /// What `depth` holds.
    pub depth_kind: DepthKind,
}

impl GpuFrame<'_> {
    /// The frame's size.
    pub fn size(&self) -> Size {
        Size::new(self.width as usize, self.height as usize)
    }

    /// True when the maps are textures (they must both be textures or both buffers).
    pub(crate) fn maps_are_textures(&self) -> Result<bool> {
        match (self.disparity, self.depth) {
            (GpuMap::Texture(_), GpuMap::Texture(_)) => Ok(true),
            (GpuMap::Buffer(_), GpuMap::Buffer(_)) => Ok(false),
            _ => Err(Error::InvalidInput(
                "disparity and depth must both be textures or both be buffers".into(),
            )),
        }
    }

    /// Checks sizes, formats and usages against what the shaders need.
    pub(crate) fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::InvalidInput(format!(
                "frame is {}×{}; both sides must be at least 1",
                self.width, self.height
            )));
        }
        let size = (self.width, self.height);
        let texture = |what: &str, view: &wgpu::TextureView, r32: bool| {
            let t = view.texture();
            if (t.width(), t.height()) != size {
                return Err(Error::InvalidInput(format!(
                    "{what} texture is {}×{}, the frame is {}×{}",
                    t.width(),
                    t.height(),
                    size.0,
                    size.1
                )));
            }
            if !t.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) {
                return Err(Error::InvalidInput(format!(
                    "{what} texture lacks TEXTURE_BINDING usage"
                )));
            }
            if r32 && t.format() != wgpu::TextureFormat::R32Float {
                return Err(Error::InvalidInput(format!(
                    "{what} texture is {:?}, expected R32Float",
                    t.format()
                )));
            }
            Ok(())
        };
        texture("left", self.left, false)?;
        check_left_format(self.left.texture())?;
        let needed = u64::from(self.width) * u64::from(self.height) * 4;
        for (what, map) in [("disparity", self.disparity), ("depth", self.depth)] {
            match map {
                GpuMap::Texture(v) => texture(what, v, true)?,
                GpuMap::Buffer(b) => {
                    if b.size() < needed {
                        return Err(Error::InvalidInput(format!(
                            "{what} buffer has {} bytes, the frame needs {needed}",
                            b.size()
                        )));
                    }
                    if !b.usage().contains(wgpu::BufferUsages::STORAGE) {
                        return Err(Error::InvalidInput(format!(
                            "{what} buffer lacks STORAGE usage"
                        )));
                    }
                }
            }
        }
        self.maps_are_textures().map(|_| ())
    }
}

/// Colour formats a left image usually comes in, all accepted (any other float-sampled, non-sRGB
/// colour format is too); named in the error for a format that is not.
pub const LEFT_FORMATS: [wgpu::TextureFormat; 5] = [
    wgpu::TextureFormat::Rgba8Unorm,
    wgpu::TextureFormat::Bgra8Unorm,
    wgpu::TextureFormat::Rgb10a2Unorm,
    wgpu::TextureFormat::Rgba16Float,
    wgpu::TextureFormat::Rgba32Float,
];

/// The left texture must be single-sampled, 2-D, and of a float-sampled, non-sRGB colour format.
fn check_left_format(texture: &wgpu::Texture) -> Result<()> {
    let format = texture.format();
    let accepted = || {
        LEFT_FORMATS
            .iter()
            .map(|f| format!("{f:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if format.is_srgb() {
        return Err(Error::InvalidInput(format!(
            "left texture is {format:?}: sRGB formats are refused, as sampling one linearises the \
             code values the network takes; pass a view of it as {:?} (create the texture with \
             that in view_formats), or one of: {}",
            format.remove_srgb_suffix(),
            accepted()
        )));
    }
    let float = matches!(
        format.sample_type(None, None),
        Some(wgpu::TextureSampleType::Float { .. })
    );
    if !float || format.is_depth_stencil_format() {
        return Err(Error::InvalidInput(format!(
            "left texture is {format:?}, which the shaders cannot sample as float colour; \
             expected a non-sRGB colour format such as {}",
            accepted()
        )));
    }
    if texture.dimension() != wgpu::TextureDimension::D2 || texture.sample_count() != 1 {
        return Err(Error::InvalidInput(format!(
            "left texture is {:?} with {} samples; expected a single-sampled 2-D texture",
            texture.dimension(),
            texture.sample_count()
        )));
    }
    Ok(())
}

/// One result texture and its default view.
#[derive(Clone, Debug)]
pub struct OutputTexture {
    /// The texture (`R32Float`, `TEXTURE_BINDING | STORAGE_BINDING | COPY_SRC`, frame-sized).
    pub texture: wgpu::Texture,
    /// Its default view, for binding.
    pub view: wgpu::TextureView,
}

impl OutputTexture {
    fn new(texture: wgpu::Texture) -> Self {
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        Self { texture, view }
    }
}

/// The results of a frame, on the GPU (see the module docs for formats and usages).
#[derive(Clone, Debug)]
pub struct RefinedTextures {
    /// Refined disparity in pixels.
    pub disparity: OutputTexture,
    /// "Stereo not trusted", `1 − W` ([`crate::Refined::occlusion`]).
    pub occlusion: OutputTexture,
    /// Refined inverse depth in disparity units.
    pub inverse_depth: OutputTexture,
}

impl RefinedTextures {
    /// The three result textures with their default views.
    pub(crate) fn new(
        disparity: wgpu::Texture,
        occlusion: wgpu::Texture,
        inverse_depth: wgpu::Texture,
    ) -> Self {
        Self {
            disparity: OutputTexture::new(disparity),
            occlusion: OutputTexture::new(occlusion),
            inverse_depth: OutputTexture::new(inverse_depth),
        }
    }

    /// The three in binding order: disparity, occlusion, inverse depth.
    pub(crate) fn all(&self) -> [&OutputTexture; 3] {
        [&self.disparity, &self.occlusion, &self.inverse_depth]
    }
}
