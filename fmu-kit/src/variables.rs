//! The shape of a value-reference table: one row per FMI variable. An FMU's getters and
//! setters dispatch on its table and its `modelDescription.xml` is generated from it, so the
//! two cannot drift apart.

/// FMI 3 base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A 64-bit float.
    Float64,
    /// A 64-bit unsigned integer.
    UInt64,
    /// A string.
    String,
}

/// Causality (with the variability and initial it implies here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `time`.
    Independent,
    /// A fixed parameter (settable before initialization ends).
    Parameter,
    /// A structural parameter fixing an array size (fixed: FMPy cannot enter
    /// Configuration Mode, so sizes stay at the packaged scene's grid).
    Structural,
    /// A continuous input (start 0).
    Input,
    /// A calculated output.
    Output,
    /// A discrete calculated output.
    DiscreteOutput,
}

/// One variable.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    /// Value reference.
    pub vr: u32,
    /// Name in modelDescription.xml.
    pub name: &'static str,
    /// Its type.
    pub kind: Kind,
    /// Its causality.
    pub role: Role,
    /// Array shape, outermost first.
    pub dims: &'static [Dim],
    /// Description in modelDescription.xml.
    pub description: &'static str,
    /// Unit, if it has one.
    pub unit: Option<&'static str>,
}

/// One array dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// The value of a structural parameter.
    Of(u32),
    /// A literal size.
    Fixed(u64),
}

/// The variable with value reference `vr` in `table`.
pub fn find(table: &'static [Var], vr: u32) -> Option<&'static Var> {
    table.iter().find(|v| v.vr == vr)
}

/// Number of values of `v`, with `structural` giving each structural parameter's value
/// (a scalar has one).
pub fn size(v: &Var, structural: impl Fn(u32) -> Option<u64>) -> usize {
    v.dims
        .iter()
        .map(|d| match d {
            Dim::Of(vr) => structural(*vr).unwrap_or(1),
            Dim::Fixed(n) => *n,
        })
        .product::<u64>() as usize
}
