//! [`RenderParams`] and [`View`]: what to draw, from where, at which size.

use crate::Error;

/// Largest accepted image side in pixels. With 4x4 supersampling the sample grid is then 65,536
/// samples wide, which keeps the 8-bit sub-sample fixed-point coordinates far inside `i64` edge
/// functions (products stay below 2^50) and a buffer allocation a user asked for on purpose.
pub const MAX_SIDE: u32 = 16_384;

/// A named camera direction. The renderer treats `+Y` as up (the convention of most scans and of
/// the OBJ and PLY files in `data/`), `+Z` as towards the front and `+X` as to the right of the
/// front view. The camera is orthographic: parallel planes stay parallel and an axis-aligned
/// face seen head-on is one flat, uniformly shaded polygon.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum View {
    /// Camera on `+Z` looking at `-Z`; `+X` right, `+Y` up.
    Front,
    /// Camera on `-Z` looking at `+Z`; `-X` right, `+Y` up.
    Back,
    /// Camera on `-X` looking at `+X`; `+Z` right, `+Y` up.
    Left,
    /// Camera on `+X` looking at `-X`; `-Z` right, `+Y` up.
    Right,
    /// Camera on `+Y` looking down; `+X` right, `-Z` up (the front at the bottom of the image).
    Top,
    /// Camera on `-Y` looking up; `+X` right, `+Z` up.
    Bottom,
    /// Camera on the `(1, 1, 1)` diagonal (front, right and top faces of a cube visible), with
    /// `+Y` projected to up. The default: it shows three faces of a cube at once.
    #[default]
    Iso,
}

impl View {
    /// Every view, in the order of the command line's help.
    pub const ALL: [View; 7] =
        [View::Front, View::Back, View::Left, View::Right, View::Top, View::Bottom, View::Iso];

    /// The lower-case name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Back => "back",
            View::Left => "left",
            View::Right => "right",
            View::Top => "top",
            View::Bottom => "bottom",
            View::Iso => "iso",
        }
    }
}

impl std::fmt::Display for View {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for View {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        View::ALL
            .into_iter()
            .find(|v| v.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| Error::UnknownView { name: s.to_string() })
    }
}

/// Thin dark lines drawn over the shading where the surface has a silhouette (the mesh against the
/// background, or in front of a farther part of itself) or a crease (adjacent faces whose normals
/// differ by more than [`Lines::crease_angle_rad`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lines {
    /// Dihedral angle in radians above which a visible edge between two faces is drawn; in
    /// `(0, pi]`, `pi` draws silhouettes only. Default 40 degrees: the 90 degree edges of a
    /// stylized cube are drawn while the 5-20 degree steps between neighbouring faces of a smooth
    /// million-face scan are not.
    pub crease_angle_rad: f64,
    /// Line colour, sRGB. Default a near-black blue-grey `[40, 42, 48]`.
    pub color: [u8; 3],
}

impl Default for Lines {
    fn default() -> Self {
        Self { crease_angle_rad: 40f64.to_radians(), color: [40, 42, 48] }
    }
}

/// What to draw and how. Every field has a default (see [`RenderParams::default`]), so the usual
/// call is `RenderParams { view: View::Front, ..Default::default() }`.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderParams {
    /// Image width in pixels, `1..=MAX_SIDE`. Default 800.
    pub width: u32,
    /// Image height in pixels, `1..=MAX_SIDE`. Default 800.
    pub height: u32,
    /// Camera direction. Default [`View::Iso`].
    pub view: View,
    /// Background, sRGB with straight alpha; alpha 0 gives a transparent PNG. Default opaque
    /// white `[255, 255, 255, 255]`.
    pub background: [u8; 4],
    /// Empty border around the mesh's projected bounding box on each side, as a fraction of the
    /// image's smaller side, in `[0, 0.45]`. Default 0.05.
    pub margin: f64,
    /// Supersampling factor per axis (`2` = 2x2 samples per pixel, averaged in linear light), in
    /// `1..=4`. Default 2: enough to smooth silhouettes and facet borders, a quarter of 4x4's cost.
    pub samples_per_axis: u32,
    /// Colour of the outside (front side) of faces, sRGB. Default a light clay `[206, 196, 182]`.
    pub front_color: [u8; 3],
    /// Colour of faces seen from behind (holes, flipped faces, open boundaries), sRGB. Default a
    /// saturated red `[214, 64, 72]` that no lighting of the front colour can produce.
    pub back_color: [u8; 3],
    /// Silhouette and crease lines, or `None` for shading only. Default `Some(Lines::default())`.
    pub lines: Option<Lines>,
}

impl Default for RenderParams {
    fn default() -> Self {
        Self {
            width: 800,
            height: 800,
            view: View::Iso,
            background: [255, 255, 255, 255],
            margin: 0.05,
            samples_per_axis: 2,
            front_color: [206, 196, 182],
            back_color: [214, 64, 72],
            lines: Some(Lines::default()),
        }
    }
}

impl RenderParams {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`Error::InvalidSize`] or [`Error::InvalidParam`] naming the field.
    pub fn validate(&self) -> Result<(), Error> {
        if !(1..=MAX_SIDE).contains(&self.width) || !(1..=MAX_SIDE).contains(&self.height) {
            return Err(Error::InvalidSize { width: self.width, height: self.height, max: MAX_SIDE });
        }
        if !(0.0..=0.45).contains(&self.margin) {
            return Err(Error::InvalidParam {
                name: "margin",
                value: self.margin.to_string(),
                range: "[0, 0.45]",
            });
        }
        if !(1..=4).contains(&self.samples_per_axis) {
            return Err(Error::InvalidParam {
                name: "samples_per_axis",
                value: self.samples_per_axis.to_string(),
                range: "1..=4",
            });
        }
        if let Some(lines) = &self.lines {
            let a = lines.crease_angle_rad;
            if !(a > 0.0 && a <= std::f64::consts::PI) {
                return Err(Error::InvalidParam {
                    name: "lines.crease_angle_rad",
                    value: a.to_string(),
                    range: "(0, pi]",
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_names_round_trip() {
        for v in View::ALL {
            assert_eq!(v.name().parse::<View>().unwrap(), v);
        }
        assert!("sideways".parse::<View>().is_err());
        assert_eq!("ISO".parse::<View>().unwrap(), View::Iso);
    }

    #[test]
    fn validate_names_the_field() {
        let p = RenderParams { margin: 0.7, ..Default::default() };
        assert!(p.validate().unwrap_err().to_string().contains("margin"));
        let p = RenderParams { width: 0, ..Default::default() };
        assert!(matches!(p.validate(), Err(Error::InvalidSize { .. })));
        let p = RenderParams { samples_per_axis: 0, ..Default::default() };
        assert!(p.validate().is_err());
        assert!(RenderParams::default().validate().is_ok());
    }
}
