//! The image paths of `display`: the deferred image (the linear part composed into the pending
//! map, the rest in the `display_encoding` attr) and the eager fused encode.

use specgraph_core::{Image, NodeError};

use specgraph_spectra::display::deferred::{
    DisplayEncoding, TransferData, ATTR as DISPLAY_ENCODING,
};
use specgraph_spectra::display::encode::{
    count_out_of_gamut, encode_image_f32, encode_image_u16, encode_image_u8,
};

use super::{Display, DisplayChain, Encoding};

impl Display {
    /// The deferred display image (module doc): the chain's linear part composed into the
    /// pending map, the non-linear part in the `display_encoding` attr. Also returns the
    /// out-of-gamut pixel count (one read-only pass).
    pub fn defer_image(
        &self,
        img: &Image,
        chain: &DisplayChain,
    ) -> Result<(Image, usize), NodeError> {
        let mut out = img.then_linear(&chain.map);
        let full = out
            .pending
            .as_ref()
            .ok_or_else(|| NodeError::invalid("display: no pending map after composing"))?;
        let matrix: Vec<f32> = full.data.iter().map(|&v| v as f32).collect();
        let oog = count_out_of_gamut(&out.data, out.stored_channels(), &matrix)
            .map_err(NodeError::invalid)?;
        let enc = DisplayEncoding {
            profile: chain.profile.id.clone(),
            transfer: TransferData::from(&chain.profile.transfer),
            gamut: self.gamut,
            luminance: chain.profile.luminance(),
            encoding: self.encoding,
        };
        out.attrs
            .insert("display_profile".into(), chain.profile.name.clone());
        out.attrs.insert(DISPLAY_ENCODING.into(), enc.to_json());
        Ok((out, oog))
    }

    /// Fuse the image's pending map with the display's linear part and run the kernel once.
    pub fn encode_image(
        &self,
        img: &Image,
        chain: &DisplayChain,
    ) -> Result<(Image, usize), NodeError> {
        let full = match &img.pending {
            Some(p) => chain.map.compose(p),
            None => chain.map.clone(),
        };
        let channels = img.stored_channels();
        let matrix: Vec<f32> = full.data.iter().map(|&v| v as f32).collect();
        let px = img.pixels();
        let n = px
            .checked_mul(3)
            .ok_or_else(|| NodeError::invalid("image too large"))?;
        let mut out = vec![0f32; n];
        let bad = |e: specgraph_spectra::display::encode::EncodeError| NodeError::invalid(e);
        let oog = match self.encoding {
            Encoding::U8 => {
                let mut codes = vec![0u8; n];
                let k = encode_image_u8(&img.data, channels, &matrix, &chain.encoder, &mut codes)
                    .map_err(bad)?;
                out.iter_mut()
                    .zip(&codes)
                    .for_each(|(o, &c)| *o = c as f32 / 255.0);
                k
            }
            Encoding::U16 => {
                let mut codes = vec![0u16; n];
                let k = encode_image_u16(&img.data, channels, &matrix, &chain.encoder, &mut codes)
                    .map_err(bad)?;
                out.iter_mut()
                    .zip(&codes)
                    .for_each(|(o, &c)| *o = c as f32 / 65535.0);
                k
            }
            Encoding::F32 | Encoding::Linear => {
                encode_image_f32(&img.data, channels, &matrix, &chain.encoder, &mut out)
                    .map_err(bad)?
            }
        };
        let mut image = Image::new(img.width, img.height, self.out_layout(&chain.profile), out);
        image.attrs = img.attrs.clone();
        image
            .attrs
            .insert("display_profile".into(), chain.profile.name.clone());
        Ok((image, oog))
    }
}
