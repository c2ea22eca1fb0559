//! A serde serializer that builds Python objects directly: the dict that `json.loads` would
//! make of `serde_json::to_string(v)`, without the text in between (issue 14: parsing the
//! summary's ≈ 85 shortest-round-trip floats back from text was most of `simulate`'s fixed
//! cost). It follows serde_json's data model so that the result is equal, key order included:
//! structs and maps are dicts in serialization order (a repeated key keeps its first place and
//! its last value, as `json.loads`), sequences and tuples lists, `None` and units `None`,
//! a non-finite float `None` (serde_json writes `null`), an `f32` the `f64` of its shortest
//! decimal (what the text would hold), an enum variant with data `{variant: data}`; map keys
//! are strings (integers, bools and finite floats written as serde_json writes them).
use std::collections::HashMap;
use std::fmt::Display;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::{Mutex, OnceLock};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use pyo3::BoundObject;
use serde::ser::{self, Serialize};

#[derive(Debug)]
pub struct Error(pub String);

impl Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

impl ser::Error for Error {
    fn custom<T: Display>(msg: T) -> Self {
        Error(msg.to_string())
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error(e.to_string())
    }
}

type Obj<'py> = Bound<'py, PyAny>;
type Res<'py> = Result<Obj<'py>, Error>;

/// `v` as Python objects (see the module's doc).
pub fn to_py<'py, T: Serialize + ?Sized>(py: Python<'py>, v: &T) -> Res<'py> {
    v.serialize(Ser { py })
}

fn obj<'py, T>(py: Python<'py>, v: T) -> Res<'py>
where
    T: IntoPyObject<'py>,
    T::Error: Into<PyErr>,
{
    Ok(v.into_pyobject(py).map_err(Into::into)?.into_any().into_bound())
}

/// `{name: value}`: an enum variant with data.
fn tagged<'py>(py: Python<'py>, name: &str, value: Obj<'py>) -> Res<'py> {
    let d = PyDict::new(py);
    d.set_item(name, value)?;
    Ok(d.into_any())
}

/// The integer and bool methods of a serializer, each `$body` with `v` the value.
macro_rules! scalars {
    ($ret:ty, |$s:ident, $v:ident| $body:expr) => {
        scalars!(@ $ret, $s, $v, $body, serialize_bool: bool, serialize_i8: i8, serialize_i16: i16,
            serialize_i32: i32, serialize_i64: i64, serialize_i128: i128, serialize_u8: u8,
            serialize_u16: u16, serialize_u32: u32, serialize_u64: u64, serialize_u128: u128);
    };
    (@ $ret:ty, $s:ident, $v:ident, $body:expr, $($m:ident: $t:ty),*) => {
        $(fn $m($s, $v: $t) -> $ret {
            $body
        })*
    };
}

/// The element-by-element traits of a list (`$push` one element, then `done`).
macro_rules! compound {
    ($ty:ident, $push:ident, $($tr:ident::$m:ident),*) => {
        $(impl<'py> ser::$tr for $ty<'py> {
            type Ok = Obj<'py>;
            type Error = Error;
            fn $m<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
                self.$push(v)
            }
            fn end(self) -> Res<'py> {
                self.done()
            }
        })*
    };
}

/// `value`, or `{variant: value}` for an enum variant's data.
fn wrapped<'py>(py: Python<'py>, variant: Option<&'static str>, value: Obj<'py>) -> Res<'py> {
    match variant {
        Some(name) => tagged(py, name, value),
        None => Ok(value),
    }
}

#[derive(Clone, Copy)]
struct Ser<'py> {
    py: Python<'py>,
}

fn float(py: Python<'_>, v: f64) -> Res<'_> {
    if v.is_finite() {
        obj(py, v)
    } else {
        Ok(py.None().into_bound(py))
    }
}

/// An `f32` as the `f64` that its text in serde_json's output would parse to.
fn f32_as_text(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::NAN)
}

impl<'py> ser::Serializer for Ser<'py> {
    type Ok = Obj<'py>;
    type Error = Error;
    type SerializeSeq = Seq<'py>;
    type SerializeTuple = Seq<'py>;
    type SerializeTupleStruct = Seq<'py>;
    type SerializeTupleVariant = Seq<'py>;
    type SerializeMap = Map<'py>;
    type SerializeStruct = Map<'py>;
    type SerializeStructVariant = Map<'py>;

    scalars!(Res<'py>, |self, v| obj(self.py, v));
    fn serialize_f32(self, v: f32) -> Res<'py> {
        float(self.py, f32_as_text(v))
    }
    fn serialize_f64(self, v: f64) -> Res<'py> {
        float(self.py, v)
    }
    fn serialize_char(self, v: char) -> Res<'py> {
        obj(self.py, v)
    }
    fn serialize_str(self, v: &str) -> Res<'py> {
        obj(self.py, v)
    }
    fn serialize_bytes(self, v: &[u8]) -> Res<'py> {
        Ok(PyList::new(self.py, v)?.into_any())
    }
    fn serialize_none(self) -> Res<'py> {
        Ok(self.py.None().into_bound(self.py))
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Res<'py> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Res<'py> {
        self.serialize_none()
    }
    fn serialize_unit_struct(self, _: &'static str) -> Res<'py> {
        self.serialize_none()
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, variant: &'static str) -> Res<'py> {
        obj(self.py, variant)
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> Res<'py> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> Res<'py> {
        tagged(self.py, variant, v.serialize(self)?)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Seq<'py>, Error> {
        Ok(Seq::new(self.py, None))
    }
    fn serialize_tuple(self, len: usize) -> Result<Seq<'py>, Error> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<Seq<'py>, Error> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Seq<'py>, Error> {
        Ok(Seq::new(self.py, Some(variant)))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Map<'py>, Error> {
        Ok(Map::new(self.py, None))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Map<'py>, Error> {
        Ok(Map::new(self.py, None))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Map<'py>, Error> {
        Ok(Map::new(self.py, Some(variant)))
    }
}

/// A struct's field name as an interned Python string, made once per name for the process
/// (the names are `'static`; found again by address): its hash is computed once, and a dict
/// compares it with its own keys by identity.
fn field_name<'py>(py: Python<'py>, key: &'static str) -> Bound<'py, PyString> {
    type Names = HashMap<(usize, usize), Py<PyString>, BuildHasherDefault<AddressHasher>>;
    static NAMES: OnceLock<Mutex<Names>> = OnceLock::new();
    let id = (key.as_ptr() as usize, key.len());
    let mut names = NAMES
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    names
        .entry(id)
        .or_insert_with(|| PyString::intern(py, key).unbind())
        .bind(py)
        .clone()
}

/// The hash of a (pointer, length) key: a multiply-rotate mix (std's SipHash was a third of
/// the conversion's cost).
#[derive(Default)]
struct AddressHasher(u64);

impl Hasher for AddressHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0.rotate_left(5) ^ n).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn write_usize(&mut self, n: usize) {
        self.write_u64(n as u64);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

/// A list being filled; `variant` wraps it as `{variant: list}` at the end.
pub struct Seq<'py> {
    py: Python<'py>,
    list: Bound<'py, PyList>,
    variant: Option<&'static str>,
}

impl<'py> Seq<'py> {
    fn new(py: Python<'py>, variant: Option<&'static str>) -> Self {
        Seq {
            py,
            list: PyList::empty(py),
            variant,
        }
    }
    fn push<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        self.list.append(v.serialize(Ser { py: self.py })?)?;
        Ok(())
    }
    fn done(self) -> Res<'py> {
        wrapped(self.py, self.variant, self.list.into_any())
    }
}

compound!(
    Seq,
    push,
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

/// A dict being filled (a struct's fields or a map's entries); `variant` as for [`Seq`].
pub struct Map<'py> {
    py: Python<'py>,
    dict: Bound<'py, PyDict>,
    key: Option<Obj<'py>>,
    variant: Option<&'static str>,
}

impl<'py> Map<'py> {
    fn new(py: Python<'py>, variant: Option<&'static str>) -> Self {
        Map {
            py,
            dict: PyDict::new(py),
            key: None,
            variant,
        }
    }
    fn field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), Error> {
        self.dict
            .set_item(field_name(self.py, key), v.serialize(Ser { py: self.py })?)?;
        Ok(())
    }
    fn done(self) -> Res<'py> {
        wrapped(self.py, self.variant, self.dict.into_any())
    }
}

impl<'py> ser::SerializeMap for Map<'py> {
    type Ok = Obj<'py>;
    type Error = Error;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, k: &T) -> Result<(), Error> {
        self.key = Some(obj(self.py, k.serialize(KeySer)?)?);
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        let k = self
            .key
            .take()
            .ok_or_else(|| Error("serialize_value before serialize_key".into()))?;
        self.dict.set_item(k, v.serialize(Ser { py: self.py })?)?;
        Ok(())
    }
    fn end(self) -> Res<'py> {
        self.done()
    }
}

/// A struct's fields, plain or of an enum variant.
macro_rules! fields {
    ($($tr:ident),*) => {
        $(impl<'py> ser::$tr for Map<'py> {
            type Ok = Obj<'py>;
            type Error = Error;
            fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), Error> {
                self.field(key, v)
            }
            fn end(self) -> Res<'py> {
                self.done()
            }
        })*
    };
}

fields!(SerializeStruct, SerializeStructVariant);

/// A map key as the string serde_json writes for it; what serde_json refuses as a key is an
/// error here too.
struct KeySer;

fn key_error() -> Error {
    Error("key must be a string".into())
}

impl ser::Serializer for KeySer {
    type Ok = String;
    type Error = Error;
    type SerializeSeq = ser::Impossible<String, Error>;
    type SerializeTuple = ser::Impossible<String, Error>;
    type SerializeTupleStruct = ser::Impossible<String, Error>;
    type SerializeTupleVariant = ser::Impossible<String, Error>;
    type SerializeMap = ser::Impossible<String, Error>;
    type SerializeStruct = ser::Impossible<String, Error>;
    type SerializeStructVariant = ser::Impossible<String, Error>;

    scalars!(Result<String, Error>, |self, v| Ok(v.to_string()));
    // Floats as keys: serde_json's own text of the number (finite only).
    fn serialize_f32(self, v: f32) -> Result<String, Error> {
        if v.is_finite() {
            serde_json::to_string(&v).map_err(|e| Error(e.to_string()))
        } else {
            Err(key_error())
        }
    }
    fn serialize_f64(self, v: f64) -> Result<String, Error> {
        if v.is_finite() {
            serde_json::to_string(&v).map_err(|e| Error(e.to_string()))
        } else {
            Err(key_error())
        }
    }
    fn serialize_char(self, v: char) -> Result<String, Error> {
        Ok(v.to_string())
    }
    fn serialize_str(self, v: &str) -> Result<String, Error> {
        Ok(v.to_string())
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<String, Error> {
        Err(key_error())
    }
    fn serialize_none(self) -> Result<String, Error> {
        Err(key_error())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<String, Error> {
        Err(key_error())
    }
    fn serialize_unit(self) -> Result<String, Error> {
        Err(key_error())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<String, Error> {
        Err(key_error())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, variant: &'static str) -> Result<String, Error> {
        Ok(variant.to_string())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<String, Error> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<String, Error> {
        Err(key_error())
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, Error> {
        Err(key_error())
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Error> {
        Err(key_error())
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeTupleStruct, Error> {
        Err(key_error())
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Error> {
        Err(key_error())
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Error> {
        Err(key_error())
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeStruct, Error> {
        Err(key_error())
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Error> {
        Err(key_error())
    }
}
