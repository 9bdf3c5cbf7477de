//! Value types shared by every kind's keys: exact-length arrays,
//! colours, scalars or texture names, scales. Plain serde types; the
//! readers that check them are `Ctx`'s.

use serde::Deserialize;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use std::marker::PhantomData;

/// Exactly `N` values, `[a, b, …]`. (serde's own fixed-size arrays take the
/// first `N` elements of a longer list and silently drop the rest; a
/// fourth coordinate is a mistake the user should hear about.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixed<T, const N: usize>(pub [T; N]);

impl<'de, T, const N: usize> Deserialize<'de> for Fixed<T, N>
where
    T: Deserialize<'de> + Copy + Default,
{
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ExactVisitor<T, const N: usize>(PhantomData<T>);
        impl<'de, T, const N: usize> Visitor<'de> for ExactVisitor<T, N>
        where
            T: Deserialize<'de> + Copy + Default,
        {
            type Value = Fixed<T, N>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "an array of {N} numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut out = [T::default(); N];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                let mut n = N;
                while seq.next_element::<de::IgnoredAny>()?.is_some() {
                    n += 1;
                }
                if n > N {
                    return Err(de::Error::invalid_length(n, &self));
                }
                Ok(Fixed(out))
            }
        }
        d.deserialize_seq(ExactVisitor::<T, N>(PhantomData))
    }
}

/// `[T; N]` that rejects a longer list (see [`Fixed`]).
pub(crate) fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Copy + Default,
{
    Fixed::<T, N>::deserialize(d).map(|f| f.0)
}

/// `Option<[T; N]>` that rejects a longer list (see [`Fixed`]).
pub(crate) fn exact_opt<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Copy + Default,
{
    Option::<Fixed<T, N>>::deserialize(d).map(|o| o.map(|f| f.0))
}

/// `Option<Vec<[T; N]>>` whose items reject a longer list (see [`Fixed`]).
pub(crate) fn exact_vec<'de, D, T, const N: usize>(d: D) -> Result<Option<Vec<[T; N]>>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Copy + Default,
{
    Option::<Vec<Fixed<T, N>>>::deserialize(d)
        .map(|o| o.map(|v| v.into_iter().map(|f| f.0).collect()))
}

/// RGB triple `[r, g, b]` (linear Rec.709) or one grey value.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, expecting = "expected a colour: one grey value or [r, g, b]")]
pub enum ColorValue {
    Grey(f64),
    Rgb(#[serde(deserialize_with = "exact")] [f64; 3]),
}

/// A colour, or the name of a texture.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(
    untagged,
    expecting = "expected a colour (one grey value or [r, g, b]) or the name of a texture"
)]
pub enum ColorOrTexture {
    Grey(f64),
    Rgb(#[serde(deserialize_with = "exact")] [f64; 3]),
    Texture(String),
}

/// A number, the name of a texture (its red channel), or one channel of a
/// texture times a factor: `{ texture = "mr", channel = "b", factor = 1 }`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(
    untagged,
    expecting = "expected a number, the name of a texture, or { texture = NAME, channel = \"r\" | \"g\" | \"b\", factor = X }"
)]
pub enum ScalarOrTexture {
    Value(f64),
    Texture(String),
    Channel(ChannelDesc),
}

/// One channel of a named texture, times a factor.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChannelDesc {
    /// The texture's name.
    pub texture: String,
    /// `"r"` (default), `"g"` or `"b"`.
    pub channel: Option<String>,
    /// Multiplies the channel (default 1).
    pub factor: Option<f64>,
}

/// A uniform scale factor or per-axis `[x, y, z]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, expecting = "expected a scale: one number or [x, y, z]")]
pub enum ScaleValue {
    Uniform(f64),
    PerAxis(#[serde(deserialize_with = "exact")] [f64; 3]),
}
