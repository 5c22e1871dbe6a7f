//! Bounded integers: the type of a specification variable `x: LO..=HI`.

use core::fmt;

/// An integer in `LO..=HI`. The constructor checks the range, so a value of this type is
/// always one the specification allows.
///
/// ```
/// use uas_runtime::Bounded;
/// type Altitude = Bounded<0, 5>;
/// let a = Altitude::new(3).unwrap();
/// assert_eq!(a.get(), 3);
/// assert!(Altitude::new(6).is_err());
/// assert_eq!(Altitude::saturating(-4), Altitude::MIN);
/// ```
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Bounded<const LO: i64, const HI: i64>(i64);

/// A value outside the range of a [`Bounded`] type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct OutOfRange {
    /// The value given.
    pub value: i64,
    /// The smallest allowed value.
    pub lo: i64,
    /// The largest allowed value.
    pub hi: i64,
}

impl fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} is outside the range {}..={}",
            self.value, self.lo, self.hi
        )
    }
}

impl core::error::Error for OutOfRange {}

impl<const LO: i64, const HI: i64> Bounded<LO, HI> {
    /// The smallest value.
    pub const MIN: Self = Bounded(LO);
    /// The largest value.
    pub const MAX: Self = Bounded(HI);

    /// `value` if it lies in `LO..=HI`.
    pub const fn new(value: i64) -> Result<Self, OutOfRange> {
        if value >= LO && value <= HI {
            Ok(Bounded(value))
        } else {
            Err(OutOfRange {
                value,
                lo: LO,
                hi: HI,
            })
        }
    }

    /// `value` clamped into `LO..=HI`.
    pub const fn saturating(value: i64) -> Self {
        if value < LO {
            Bounded(LO)
        } else if value > HI {
            Bounded(HI)
        } else {
            Bounded(value)
        }
    }

    /// The value.
    pub const fn get(self) -> i64 {
        self.0
    }

    /// The value's offset from `LO` (its code in the strategy tables).
    pub const fn code(self) -> u32 {
        (self.0 - LO) as u32
    }

    /// The value with the given offset from `LO`, clamped into the range.
    pub const fn from_code(code: u32) -> Self {
        Self::saturating(LO.saturating_add(code as i64))
    }
}

impl<const LO: i64, const HI: i64> Default for Bounded<LO, HI> {
    /// The smallest value.
    fn default() -> Self {
        Self::MIN
    }
}

impl<const LO: i64, const HI: i64> fmt::Debug for Bounded<LO, HI> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.0, f)
    }
}

impl<const LO: i64, const HI: i64> fmt::Display for Bounded<LO, HI> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl<const LO: i64, const HI: i64> TryFrom<i64> for Bounded<LO, HI> {
    type Error = OutOfRange;
    fn try_from(value: i64) -> Result<Self, OutOfRange> {
        Self::new(value)
    }
}

impl<const LO: i64, const HI: i64> From<Bounded<LO, HI>> for i64 {
    fn from(b: Bounded<LO, HI>) -> i64 {
        b.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_is_checked() {
        type B = Bounded<-2, 3>;
        assert_eq!(B::new(-2).map(B::get), Ok(-2));
        assert_eq!(B::new(3).map(B::get), Ok(3));
        assert_eq!(
            B::new(4),
            Err(OutOfRange {
                value: 4,
                lo: -2,
                hi: 3
            })
        );
        assert!(B::new(-3).is_err());
        assert_eq!(B::saturating(100), B::MAX);
        assert_eq!(B::new(1).map(B::code), Ok(3));
        assert_eq!(B::from_code(3).get(), 1);
        assert_eq!(B::from_code(99), B::MAX);
        assert_eq!(B::try_from(0i64).map(i64::from), Ok(0));
    }
}
