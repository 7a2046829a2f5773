//! JSON output that never hides a NaN.

use serde::ser::{self, Serialize};

use crate::error::{Error, Result};

/// Pretty JSON of `value`, refusing non-finite numbers.
///
/// serde_json writes NaN and infinities as `null`, indistinguishable from a metric that is
/// undefined on purpose (those are `Option`s). So the value is first walked by [`find_non_finite`]
/// and an error names the path of the first non-finite number.
pub fn to_json<T: Serialize>(value: &T) -> Result<String> {
    if let Some(path) = find_non_finite(value) {
        return Err(Error::Output {
            what: "JSON".into(),
            detail: format!("non-finite number at `{path}`"),
        });
    }
    let mut text = serde_json::to_string_pretty(value).map_err(|e| Error::Output {
        what: "JSON".into(),
        detail: e.to_string(),
    })?;
    text.push('\n');
    Ok(text)
}

/// The path (e.g. `metrics.iae`, `design.a0[2][3]`) of the first non-finite float in `value`.
pub fn find_non_finite<T: Serialize + ?Sized>(value: &T) -> Option<String> {
    let mut audit = Audit::default();
    match value.serialize(&mut audit) {
        Err(Found) => Some(audit.path.join("")),
        Ok(()) => None,
    }
}

#[derive(Default)]
struct Audit {
    path: Vec<String>,
    index: Vec<usize>,
}

#[derive(Debug)]
struct Found;

impl std::fmt::Display for Found {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("non-finite number")
    }
}
impl std::error::Error for Found {}
impl ser::Error for Found {
    fn custom<M: std::fmt::Display>(_: M) -> Self {
        Found
    }
}

type R = std::result::Result<(), Found>;

impl Audit {
    fn float(&mut self, v: f64) -> R {
        if v.is_finite() {
            Ok(())
        } else {
            Err(Found)
        }
    }
    fn field<T: Serialize + ?Sized>(&mut self, name: String, v: &T) -> R {
        self.path.push(name);
        v.serialize(&mut *self)?;
        self.path.pop();
        Ok(())
    }
    fn element<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        let i = self.index.last_mut().map(|i| {
            *i += 1;
            *i - 1
        });
        self.field(format!("[{}]", i.unwrap_or(0)), v)
    }
    fn open(&mut self) -> std::result::Result<&mut Self, Found> {
        self.index.push(0);
        Ok(self)
    }
    fn close(&mut self) -> R {
        self.index.pop();
        Ok(())
    }
    fn key(&self, name: &str) -> String {
        if self.path.is_empty() {
            name.to_string()
        } else {
            format!(".{name}")
        }
    }
}

macro_rules! ok {
    ($($name:ident: $t:ty),*) => {
        $(fn $name(self, _: $t) -> R { Ok(()) })*
    };
}

impl ser::Serializer for &mut Audit {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = Self;
    type SerializeMap = Self;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    ok!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32, serialize_i64: i64,
        serialize_u8: u8, serialize_u16: u16, serialize_u32: u32, serialize_u64: u64, serialize_char: char,
        serialize_str: &str, serialize_bytes: &[u8], serialize_unit_struct: &'static str);

    fn serialize_f32(self, v: f32) -> R {
        self.float(v as f64)
    }
    fn serialize_f64(self, v: f64) -> R {
        self.float(v)
    }
    fn serialize_none(self) -> R {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> R {
        v.serialize(self)
    }
    fn serialize_unit(self) -> R {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> R {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> R {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> R {
        let k = self.key(variant);
        self.field(k, v)
    }
    fn serialize_seq(self, _: Option<usize>) -> std::result::Result<Self, Found> {
        self.open()
    }
    fn serialize_tuple(self, _: usize) -> std::result::Result<Self, Found> {
        self.open()
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> std::result::Result<Self, Found> {
        self.open()
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self, Found> {
        self.open()
    }
    fn serialize_map(self, _: Option<usize>) -> std::result::Result<Self, Found> {
        self.open()
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> std::result::Result<Self, Found> {
        self.open()
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self, Found> {
        self.open()
    }
}

macro_rules! seq_like {
    ($($tr:ident :: $m:ident),*) => {$(
        impl ser::$tr for &mut Audit {
            type Ok = ();
            type Error = Found;
            fn $m<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
                self.element(v)
            }
            fn end(self) -> R {
                self.close()
            }
        }
    )*};
}
seq_like!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

macro_rules! struct_like {
    ($($tr:ident),*) => {$(
        impl ser::$tr for &mut Audit {
            type Ok = ();
            type Error = Found;
            fn serialize_field<T: Serialize + ?Sized>(&mut self, name: &'static str, v: &T) -> R {
                let k = self.key(name);
                self.field(k, v)
            }
            fn end(self) -> R {
                self.close()
            }
        }
    )*};
}
struct_like!(SerializeStruct, SerializeStructVariant);

impl ser::SerializeMap for &mut Audit {
    type Ok = ();
    type Error = Found;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, _: &T) -> R {
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        self.element(v)
    }
    fn end(self) -> R {
        self.close()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;

    #[derive(Serialize)]
    struct Inner {
        values: Vec<f64>,
        maybe: Option<f64>,
    }

    #[derive(Serialize)]
    struct Outer {
        name: String,
        inner: Inner,
    }

    #[test]
    fn nan_is_found_with_its_path_and_none_is_fine() {
        let ok = Outer {
            name: "a".into(),
            inner: Inner {
                values: vec![1.0, 2.0],
                maybe: None,
            },
        };
        assert!(to_json(&ok).unwrap().contains("\"maybe\": null"));
        let bad = Outer {
            name: "a".into(),
            inner: Inner {
                values: vec![1.0, f64::NAN],
                maybe: Some(1.0),
            },
        };
        assert_eq!(find_non_finite(&bad).as_deref(), Some("inner.values[1]"));
        let msg = to_json(&bad).unwrap_err().to_string();
        assert!(msg.contains("inner.values[1]"), "{msg}");
        let inf = Inner {
            values: vec![],
            maybe: Some(f64::INFINITY),
        };
        assert_eq!(find_non_finite(&inf).as_deref(), Some("maybe"));
    }
}
