//! The variable table: the one description of a model's interface from
//! which the C ABI, the start values, the checks and the modelDescription.xml
//! are all derived. Value references are positions (the independent `time`
//! is 0, the table's entries are 1, 2, ...), so they cannot drift.
//!
//! A static model's table is a `static` array whose entries point into the
//! model (`real!(Cylinder, params.bore)`, `|m| &mut m.enabled`); a table
//! built at run time (a packed system) points into the model's own value
//! store instead ([`Field::Slot`]).

use std::borrow::Cow;
use std::marker::PhantomData;
use std::num::NonZeroU32;

/// FMI 2.0 causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

/// FMI 2.0 variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

impl Variability {
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

pub use fmi2_sys::Kind;

/// Where a static model keeps a Real: the byte offset of an `f64` field,
/// so that a get or a set is one load or store, not a call. Made only by
/// [`real!`](crate::real), which takes the offset of a field path that it
/// also borrows as `&mut f64`.
pub struct RealField<M> {
    /// The offset + 1, so that an `Option<RealField>` takes four bytes.
    offset: NonZeroU32,
    model: PhantomData<fn(&mut M)>,
}

impl<M> Clone for RealField<M> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M> Copy for RealField<M> {}

impl<M> RealField<M> {
    /// # Safety
    /// `offset` is `offset_of!(M, path)` of a path `m.path` that borrows
    /// as `&mut f64` for `m: &mut M`; [`real!`](crate::real) checks both.
    #[doc(hidden)]
    pub const unsafe fn at_offset(offset: usize) -> Self {
        assert!(offset < u32::MAX as usize, "a model's Real fields lie within its first 4 GiB");
        match NonZeroU32::new(offset as u32 + 1) {
            Some(offset) => RealField { offset, model: PhantomData },
            None => unreachable!(),
        }
    }

    #[inline(always)]
    pub fn get(self, model: &mut M) -> &mut f64 {
        // SAFETY: by `at_offset`'s contract an f64 field lies at `offset` in
        // every M: offset_of! reaches only struct fields (no enum variant,
        // no pointer), and the field borrows, so it is aligned (a packed
        // one would not). The borrow of `model` covers it.
        unsafe { &mut *(model as *mut M).cast::<u8>().add(self.offset.get() as usize - 1).cast::<f64>() }
    }
}

/// The [`RealField`] of an `f64` field of a model: `real!(Valve, params.cd)`.
///
/// ```
/// struct Params { cd: f64 }
/// struct Valve { on: bool, params: Params }
/// let mut valve = Valve { on: true, params: Params { cd: 0.6 } };
/// assert_eq!(*fmi2_export::real!(Valve, params.cd).get(&mut valve), 0.6);
/// ```
///
/// Anything but an `f64` field reached without a pointer is refused:
///
/// ```compile_fail,E0308
/// struct Model { n: u32 }
/// let _ = fmi2_export::real!(Model, n);
/// ```
///
/// ```compile_fail,E0609
/// struct Inner { x: f64 }
/// struct Model { inner: Box<Inner> }
/// let _ = fmi2_export::real!(Model, inner.x);
/// ```
///
/// ```compile_fail,E0793
/// #[repr(packed)]
/// struct Model { flag: u8, x: f64 }
/// let _ = fmi2_export::real!(Model, x);
/// ```
#[macro_export]
macro_rules! real {
    ($model:ty, $($path:tt)+) => {{
        // The path must borrow as an f64 of the model: that makes the offset sound.
        const _: fn(&mut $model) -> &mut f64 = |m| &mut m.$($path)+;
        // SAFETY: the offset of the path just checked.
        unsafe { $crate::variables::RealField::<$model>::at_offset(::core::mem::offset_of!($model, $($path)+)) }
    }};
}

/// Where a variable's value lives. Offsets and plain function pointers keep
/// a static table `static` and the lookups branch-free. Integers go through
/// a getter and a setter, so that the model may keep them as an enumeration
/// or a `usize`; the setter sees only values within the variable's range.
pub enum Field<M> {
    Real(RealField<M>),
    Integer {
        get: fn(&M) -> i32,
        set: fn(&mut M, i32),
    },
    Boolean(fn(&mut M) -> &mut bool),
    String(fn(&mut M) -> &mut String),
    /// Entry k of the model's value store of this kind ([`crate::Model::slots`]).
    Slot(Kind, usize),
}

impl<M> Clone for Field<M> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M> Copy for Field<M> {}

impl<M> Field<M> {
    pub fn kind(&self) -> Kind {
        match self {
            Field::Real(_) => Kind::Real,
            Field::Integer { .. } => Kind::Integer,
            Field::Boolean(_) => Kind::Boolean,
            Field::String(_) => Kind::String,
            Field::Slot(kind, _) => *kind,
        }
    }
}

/// A start value, as written to the modelDescription and applied at
/// instantiation and reset.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(Cow<'static, str>),
}

/// The values a variable may take. Checked when a value is set and again
/// at fmi2ExitInitializationMode; inclusive bounds are written as `min`/`max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    Any,
    /// Strictly greater than zero.
    Positive,
    /// Zero or more.
    NonNegative,
    /// Inclusive bounds.
    Between(f64, f64),
}

impl Range {
    /// `None` if `value` is allowed, else the reason it is not.
    pub fn violation(&self, value: f64) -> Option<String> {
        match *self {
            Range::Any => None,
            Range::Positive if value > 0.0 => None,
            Range::Positive => Some("must be > 0".into()),
            Range::NonNegative if value >= 0.0 => None,
            Range::NonNegative => Some("must be >= 0".into()),
            Range::Between(lo, hi) if value >= lo && value <= hi => None,
            Range::Between(lo, hi) => Some(format!("must lie in [{lo}, {hi}]")),
        }
    }

    /// The inclusive (min, max) to write into the modelDescription.
    pub fn bounds(&self) -> (Option<f64>, Option<f64>) {
        match *self {
            Range::Any | Range::Positive => (None, None),
            Range::NonNegative => (Some(0.0), None),
            Range::Between(lo, hi) => (Some(lo), Some(hi)),
        }
    }
}

/// One scalar variable of a model.
pub struct Variable<M> {
    pub name: Cow<'static, str>,
    pub field: Field<M>,
    pub causality: Causality,
    pub variability: Variability,
    pub start: Option<Start>,
    pub unit: Option<Cow<'static, str>>,
    pub description: Cow<'static, str>,
    pub range: Range,
    /// For outputs and calculated parameters: the inputs and parameters that
    /// determine the value in Initialization Mode. `None` means "all of them".
    pub initial_dependencies: Option<&'static [&'static str]>,
}

/// Stores `value` in a const fn, where the old value (a Cow or an Option of
/// one, here always without heap) cannot be dropped.
const fn put<T>(slot: &mut T, value: T) {
    std::mem::forget(std::mem::replace(slot, value));
}

impl<M> Variable<M> {
    pub const fn new(name: &'static str, field: Field<M>, causality: Causality, variability: Variability) -> Self {
        Variable {
            name: Cow::Borrowed(name),
            field,
            causality,
            variability,
            start: None,
            unit: None,
            description: Cow::Borrowed(""),
            range: Range::Any,
            initial_dependencies: None,
        }
    }

    /// A variable of a table built at run time, with owned texts.
    pub fn owned(name: String, field: Field<M>, causality: Causality, variability: Variability) -> Self {
        let mut v = Self::new("", field, causality, variability);
        v.name = Cow::Owned(name);
        v
    }

    pub const fn unit(mut self, unit: &'static str) -> Self {
        put(&mut self.unit, Some(Cow::Borrowed(unit)));
        self
    }

    pub const fn describe(mut self, text: &'static str) -> Self {
        put(&mut self.description, Cow::Borrowed(text));
        self
    }

    pub const fn range(mut self, range: Range) -> Self {
        self.range = range;
        self
    }

    /// Mark a Real output as piecewise constant (sampled).
    pub const fn discrete(mut self) -> Self {
        self.variability = Variability::Discrete;
        self
    }

    pub const fn depends_on(mut self, names: &'static [&'static str]) -> Self {
        self.initial_dependencies = Some(names);
        self
    }

    /// FMI's `initial` attribute, derived from causality; FMI 2.0 allows
    /// none on inputs.
    pub fn initial(&self) -> Option<&'static str> {
        match self.causality {
            Causality::Parameter => Some("exact"),
            Causality::Input => None,
            Causality::CalculatedParameter | Causality::Output => Some("calculated"),
        }
    }

    /// Whether fmi2SetXXX may write this variable in the given phase.
    pub fn settable(&self, initializing: bool) -> bool {
        match self.causality {
            Causality::Input => true,
            Causality::Parameter => initializing || self.variability == Variability::Tunable,
            Causality::CalculatedParameter | Causality::Output => false,
        }
    }
}

/// The constructors a table is written with: `Var::parameter(...)` for
/// `type Var = Variable<MyModel>`, so that the accessors' closures know
/// their model; Reals are given as `real!(MyModel, field)`.
impl<M> Variable<M> {
    /// A Real parameter with a start value.
    pub const fn parameter(name: &'static str, field: RealField<M>, start: f64) -> Self {
        let mut v = Self::new(name, Field::Real(field), Causality::Parameter, Variability::Fixed);
        put(&mut v.start, Some(Start::Real(start)));
        v
    }

    /// An Integer parameter with a start value and inclusive bounds, read and
    /// written through `get` and `set` (which sees only values in the bounds).
    pub const fn integer_parameter(
        name: &'static str,
        get: fn(&M) -> i32,
        set: fn(&mut M, i32),
        start: i32,
        min: i32,
        max: i32,
    ) -> Self {
        let mut v = Self::new(name, Field::Integer { get, set }, Causality::Parameter, Variability::Fixed);
        put(&mut v.start, Some(Start::Integer(start)));
        v.range = Range::Between(min as f64, max as f64);
        v
    }

    /// A Boolean parameter with a start value.
    pub const fn boolean_parameter(name: &'static str, field: fn(&mut M) -> &mut bool, start: bool) -> Self {
        let mut v = Self::new(name, Field::Boolean(field), Causality::Parameter, Variability::Fixed);
        put(&mut v.start, Some(Start::Boolean(start)));
        v
    }

    /// A Real parameter the model computes from the others (read-only).
    pub const fn calculated_parameter(name: &'static str, field: RealField<M>) -> Self {
        Self::new(name, Field::Real(field), Causality::CalculatedParameter, Variability::Fixed)
    }

    /// A continuous Real input with a start value.
    pub const fn input(name: &'static str, field: RealField<M>, start: f64) -> Self {
        let mut v = Self::new(name, Field::Real(field), Causality::Input, Variability::Continuous);
        put(&mut v.start, Some(Start::Real(start)));
        v
    }

    /// A continuous Real output, computed by the model.
    pub const fn output(name: &'static str, field: RealField<M>) -> Self {
        Variable::new(name, Field::Real(field), Causality::Output, Variability::Continuous)
    }

    /// A String parameter with a start value.
    pub const fn string_parameter(name: &'static str, field: fn(&mut M) -> &mut String, start: &'static str) -> Self {
        let mut v = Self::new(name, Field::String(field), Causality::Parameter, Variability::Fixed);
        put(&mut v.start, Some(Start::String(Cow::Borrowed(start))));
        v
    }
}
