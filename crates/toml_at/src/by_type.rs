//! Enums written as one table whose `type` key names the variant and whose other keys
//! are the variant's own: `density = { type = "npy", file = "cloud.npy" }`.
//!
//! serde's internally tagged enums (`#[serde(tag = "type")]`) read such tables, but
//! they first copy the table into a buffer and read the variant from that, so an error
//! inside the variant loses its key path and its line. [`by_type`] reads the variant
//! from the table itself when `type` is its first key (as scene files write it), so a
//! wrong value names its own key and line; only a table that gives `type` later is
//! buffered, and its errors name the table (an unknown key still by its name).
//!
//! The enum derives serde's externally tagged form as an inherent function
//! (`#[serde(remote = "Self")]`), which [`ByType::deserialize_variant`] forwards to, and
//! implements `Deserialize` with [`by_type`] ([`impl_by_type!`](crate::impl_by_type)
//! writes both impls):
//!
//! ```
//! use serde::{Deserialize, Deserializer};
//!
//! #[derive(Debug, PartialEq, Deserialize)]
//! #[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
//! enum Shape {
//!     Sphere { radius: f32 },
//!     Cube(Cube),
//!     Point,
//! }
//!
//! #[derive(Debug, PartialEq, Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct Cube {
//!     side: f32,
//! }
//!
//! impl voltrace_toml::ByType for Shape {
//!     fn deserialize_variant<'de, D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
//!         Shape::deserialize(d)
//!     }
//! }
//!
//! impl<'de> Deserialize<'de> for Shape {
//!     fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
//!         voltrace_toml::by_type(d)
//!     }
//! }
//!
//! #[derive(Debug, Deserialize)]
//! struct File {
//!     shape: Shape,
//! }
//!
//! let f: File = voltrace_toml::deserialize_toml("shape = { type = \"cube\", side = 2 }").unwrap();
//! assert_eq!(f.shape, Shape::Cube(Cube { side: 2.0 }));
//! let e = voltrace_toml::deserialize_toml::<File>("[shape]\ntype = \"sphere\"\nradius = \"x\"\n")
//!     .unwrap_err();
//! assert_eq!((e.key.as_deref(), e.line), (Some("shape.radius"), Some(3)));
//! ```

use serde::de::value::{MapAccessDeserializer, MapDeserializer};
use serde::de::{
    self, DeserializeSeed, Deserializer, EnumAccess, MapAccess, VariantAccess, Visitor,
};
use std::fmt;
use std::marker::PhantomData;

/// The key that names the variant.
pub const TAG: &str = "type";

/// Implements [`ByType`] and `Deserialize` (by [`by_type`]) for an enum that derives
/// `Deserialize` with `#[serde(remote = "Self")]`.
///
/// ```
/// #[derive(Debug, PartialEq, serde::Deserialize)]
/// #[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
/// enum Light {
///     Point { position: [f32; 3] },
///     Sky,
/// }
/// voltrace_toml::impl_by_type!(Light);
///
/// #[derive(serde::Deserialize)]
/// struct File {
///     light: Light,
/// }
/// let f: File = voltrace_toml::deserialize_toml("light = { type = \"sky\" }").unwrap();
/// assert_eq!(f.light, Light::Sky);
/// ```
#[macro_export]
macro_rules! impl_by_type {
    ($t:ty) => {
        impl $crate::ByType for $t {
            fn deserialize_variant<'de, D: $crate::__serde::Deserializer<'de>>(
                d: D,
            ) -> ::std::result::Result<Self, D::Error> {
                <$t>::deserialize(d)
            }
        }

        impl<'de> $crate::__serde::Deserialize<'de> for $t {
            fn deserialize<D: $crate::__serde::Deserializer<'de>>(
                d: D,
            ) -> ::std::result::Result<Self, D::Error> {
                $crate::by_type(d)
            }
        }
    };
}

/// An enum read by [`by_type`].
pub trait ByType: Sized {
    /// Deserializes the enum in serde's default, externally tagged form (the function
    /// `#[derive(Deserialize)] #[serde(remote = "Self")]` generates).
    fn deserialize_variant<'de, D: Deserializer<'de>>(d: D) -> Result<Self, D::Error>;
}

/// Deserializes `T` from a table whose `type` key names the variant; the table's
/// other keys are the variant's fields (none for a unit variant).
pub fn by_type<'de, D: Deserializer<'de>, T: ByType>(d: D) -> Result<T, D::Error> {
    d.deserialize_map(TableVisitor(PhantomData))
}

/// Reads the table and hands it to the enum's derived visitor.
struct TableVisitor<T>(PhantomData<T>);

impl<'de, T: ByType> Visitor<'de> for TableVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "a table with a `{TAG}` key")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<T, A::Error> {
        // `type` first: the variant reads the rest of the table where it lies
        let first = map.next_key::<String>()?;
        if first.as_deref() == Some(TAG) {
            return T::deserialize_variant(Variant(map));
        }
        // Otherwise buffer the table and move `type` to the front
        let mut entries: Vec<(String, toml::Value)> = Vec::new();
        if let Some(key) = first {
            entries.push((key, map.next_value()?));
        }
        while let Some(entry) = map.next_entry()? {
            entries.push(entry);
        }
        let Some(at) = entries.iter().position(|(k, _)| k == TAG) else {
            return Err(de::Error::missing_field(TAG));
        };
        let tag = entries.remove(at);
        entries.insert(0, tag);
        let mut rest = MapDeserializer::<_, toml::de::Error>::new(entries.into_iter());
        let read = rest
            .next_key::<String>()
            .and_then(|_| T::deserialize_variant(Variant(&mut rest)));
        read.map_err(|e| de::Error::custom(e.message()))
    }
}

/// A table whose `type` key has just been read: the enum (as a deserializer), its
/// variant name (as an [`EnumAccess`]) and the variant's fields (as a
/// [`VariantAccess`]).
struct Variant<M>(M);

impl<'de, M: MapAccess<'de>> Deserializer<'de> for Variant<M> {
    type Error = M::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, M::Error> {
        visitor.visit_enum(self)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
        byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map struct
        enum identifier ignored_any
    }
}

impl<'de, M: MapAccess<'de>> EnumAccess<'de> for Variant<M> {
    type Error = M::Error;
    type Variant = Self;

    fn variant_seed<S: DeserializeSeed<'de>>(
        mut self,
        seed: S,
    ) -> Result<(S::Value, Self), M::Error> {
        // The value of `type`, read in place so that a wrong name is located there
        let name = self.0.next_value_seed(seed)?;
        Ok((name, self))
    }
}

impl<'de, M: MapAccess<'de>> VariantAccess<'de> for Variant<M> {
    type Error = M::Error;

    fn unit_variant(mut self) -> Result<(), M::Error> {
        match self.0.next_key::<String>()? {
            Some(key) => Err(de::Error::unknown_field(&key, &[])),
            None => Ok(()),
        }
    }

    fn newtype_variant_seed<S: DeserializeSeed<'de>>(self, seed: S) -> Result<S::Value, M::Error> {
        seed.deserialize(MapAccessDeserializer::new(self.0))
    }

    fn tuple_variant<V: Visitor<'de>>(
        self,
        _len: usize,
        _visitor: V,
    ) -> Result<V::Value, M::Error> {
        Err(de::Error::custom(
            "a tuple variant cannot be read from a table",
        ))
    }

    fn struct_variant<V: Visitor<'de>>(
        self,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, M::Error> {
        visitor.visit_map(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deserialize_toml;
    use serde::Deserialize;

    /// A shape of each variant kind: struct, newtype and unit.
    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
    enum Shape {
        Sphere {
            radius: f32,
            #[serde(default)]
            centre: [f32; 3],
        },
        Cube(Cube),
        Point,
    }

    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Cube {
        side: f32,
        layout: Option<Layout>,
    }

    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Layout {
        Dense,
        Sparse,
    }

    impl ByType for Shape {
        fn deserialize_variant<'de, D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            Shape::deserialize(d)
        }
    }

    impl<'de> Deserialize<'de> for Shape {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            by_type(d)
        }
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        shape: Shape,
        more: Option<Vec<Shape>>,
    }

    fn shape(text: &str) -> Shape {
        deserialize_toml::<File>(text).unwrap().shape
    }

    /// `(key, line, message)` of the error of `text`.
    fn err(text: &str) -> (String, Option<usize>, String) {
        let e = deserialize_toml::<File>(text).unwrap_err();
        (e.key.unwrap_or_default(), e.line, e.message)
    }

    #[test]
    fn every_variant_kind_reads_inline_or_as_a_table() {
        assert_eq!(
            shape("shape = { type = \"sphere\", radius = 2 }"),
            Shape::Sphere {
                radius: 2.0,
                centre: [0.0; 3]
            }
        );
        assert_eq!(
            shape("[shape]\ntype = \"cube\"\nside = 1.5\nlayout = \"sparse\"\n"),
            Shape::Cube(Cube {
                side: 1.5,
                layout: Some(Layout::Sparse)
            })
        );
        assert_eq!(shape("shape = { type = \"point\" }"), Shape::Point);
        let f: File = deserialize_toml(
            "shape = { type = \"point\" }\nmore = [{ type = \"cube\", side = 1 }, { type = \"point\" }]\n",
        )
        .unwrap();
        assert_eq!(f.more.unwrap()[1], Shape::Point);
    }

    #[test]
    fn type_after_other_keys_still_reads() {
        assert_eq!(
            shape("shape = { radius = 3, type = \"sphere\" }"),
            Shape::Sphere {
                radius: 3.0,
                centre: [0.0; 3]
            }
        );
        assert_eq!(
            shape("[shape]\nside = 1\ntype = \"cube\"\n"),
            Shape::Cube(Cube {
                side: 1.0,
                layout: None
            })
        );
    }

    #[test]
    fn a_wrong_type_names_the_type_key_and_the_choices() {
        let (key, line, message) = err("\nshape = { type = \"cone\", radius = 1 }");
        assert_eq!((key.as_str(), line), ("shape.type", Some(2)));
        assert_eq!(
            message,
            "unknown variant `cone`, expected one of `sphere`, `cube`, `point`"
        );
        let (key, _, message) = err("shape = { type = 3 }");
        assert_eq!(key, "shape.type");
        assert!(
            message.starts_with("invalid type: integer `3`"),
            "{message}"
        );
    }

    #[test]
    fn a_value_that_is_not_a_table_says_what_is_expected() {
        let (key, line, message) = err("\nshape = 3");
        assert_eq!((key.as_str(), line), ("shape", Some(2)));
        assert_eq!(
            message,
            "invalid type: integer `3`, expected a table with a `type` key"
        );
    }

    #[test]
    fn a_missing_type_names_the_table() {
        let (key, line, message) = err("\n[shape]\nradius = 1\n");
        assert_eq!((key.as_str(), line), ("shape", Some(2)));
        assert_eq!(message, "missing field `type`");
    }

    #[test]
    fn keys_of_other_variants_are_unknown_fields_at_their_line() {
        let (key, line, message) = err("[shape]\ntype = \"sphere\"\nradius = 1\nside = 2\n");
        assert_eq!((key.as_str(), line), ("shape.side", Some(4)));
        assert!(
            message.starts_with("unknown field `side`, expected `radius` or `centre`"),
            "{message}"
        );
        let (key, line, message) = err("[shape]\ntype = \"cube\"\n\nradius = 1\n");
        assert_eq!((key.as_str(), line), ("shape.radius", Some(4)));
        assert!(message.starts_with("unknown field `radius`"), "{message}");
        let (key, line, message) = err("[shape]\ntype = \"point\"\nradius = 1\n");
        assert_eq!((key.as_str(), line), ("shape.radius", Some(3)));
        assert_eq!(message, "unknown field `radius`, there are no fields");
        // Buffered (type not first): the key is still named
        let (key, line, _) = err("[shape]\nside = 1\ntype = \"point\"\n");
        assert_eq!((key.as_str(), line), ("shape.side", Some(2)));
    }

    #[test]
    fn wrong_values_inside_a_variant_name_their_key_and_line() {
        let (key, line, message) = err("[shape]\ntype = \"cube\"\nside = 1\nlayout = \"bricks\"\n");
        assert_eq!((key.as_str(), line), ("shape.layout", Some(4)));
        assert_eq!(
            message,
            "unknown variant `bricks`, expected `dense` or `sparse`"
        );
        let (key, line, _) =
            err("shape = { type = \"sphere\", radius = 1, centre = [0, \"a\", 0] }");
        assert_eq!((key.as_str(), line), ("shape.centre[1]", Some(1)));
        let (key, line, message) = err("[shape]\ntype = \"sphere\"\n");
        assert_eq!((key.as_str(), line), ("shape", Some(1)));
        assert_eq!(message, "missing field `radius`");
        let (key, line, _) = err(
            "shape = { type = \"point\" }\nmore = [\n  { type = \"cube\", side = \"x\" },\n]\n",
        );
        assert_eq!((key.as_str(), line), ("more[0].side", Some(3)));
    }
}
