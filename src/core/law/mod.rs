//! A law as a scenario names it. Each law's module here gives, through `Law`, its parameters (the
//! scenario's law table, read with serde), all their bounds, the broadcasts it reads, its live
//! gains and its controller. `laws!` lists them: adding one is a module and its line there; the
//! compiler names any other match that must decide about it.
//! Pure: no I/O.
//!
//! A law that leaves out a required item of `Law` does not compile:
//!
//! ```compile_fail
//! use platoon_core::law::Law;
//! use platoon_core::V2vUse;
//! struct Half;
//! impl Law for Half {
//!     fn v2v_use(&self) -> V2vUse { V2vUse::None }
//! }
//! ```
//!
//! Nor does a match over the laws that forgets one:
//!
//! ```compile_fail
//! use platoon_core::law::LawSpec;
//! fn in_world(l: &LawSpec) -> bool {
//!     match l {
//!         LawSpec::EtEsoDsc(_) | LawSpec::Linear(_) | LawSpec::Acc(_) => false,
//!         LawSpec::PathCacc(_) | LawSpec::Ploeg(_) => false,
//!         LawSpec::SumoCc(_) => true,
//!     }
//! }
//! ```

pub mod acc;
pub mod degraded_cacc;
pub mod et_eso_dsc;
pub mod interface;
pub mod linear;
pub mod path_cacc;
pub mod ploeg;
pub mod sumo_cc;

use serde::{Deserialize, Serialize};

use super::acc::AccParams;
use super::linear::LinearGains;
use super::tuning::Gain;
use degraded_cacc::DegradedCaccSpec;
use et_eso_dsc::EtEsoDscSpec;
use path_cacc::PathCaccSpec;
use ploeg::PloegSpec;
use sumo_cc::SumoCcSpec;

pub use interface::{Law, LawContext, OnCar, Refused};

/// The laws: each `Variant(Spec) = "name"` makes a variant of `LawSpec` (its table's `kind`),
/// its name and its arm in the matches over the laws. The one list of them.
macro_rules! laws {
    ($($(#[doc = $doc:literal])* $variant:ident($spec:ty) = $name:literal,)+) => {
        /// The laws a scenario can name, as its `[controller]` tables give them (tag `kind`).
        #[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
        #[serde(tag = "kind")]
        pub enum LawSpec {
            $($(#[doc = $doc])* #[serde(rename = $name)] $variant($spec),)+
        }

        impl LawSpec {
            /// The law behind the variant.
            pub fn law(&self) -> &dyn Law {
                match self {
                    $(Self::$variant(l) => l,)+
                }
            }

            /// The law behind the variant, to change.
            pub fn law_mut(&mut self) -> &mut dyn Law {
                match self {
                    $(Self::$variant(l) => l,)+
                }
            }

            /// The law's name, as scenario files (`kind`), traces and tables write it.
            pub fn name(&self) -> &'static str {
                match self {
                    $(Self::$variant(_) => $name,)+
                }
            }
        }

        impl LawName {
            /// Every law's name, in `LawSpec`'s order.
            pub const NAMES: &'static [&'static str] = &[$($name,)+];
        }
    };
}

laws! {
    /// The event-triggered ESO with dynamic-surface control (Section 3).
    EtEsoDsc(EtEsoDscSpec) = "et_eso_dsc",
    /// The linear comparison law, eq. su_i (needs V2V).
    Linear(LinearGains) = "linear",
    /// Rajamani's ACC with a constant time gap, on-board sensors only.
    Acc(AccParams) = "acc",
    /// PATH CACC (Rajamani), constant spacing; predecessor's and leader's broadcasts.
    PathCacc(PathCaccSpec) = "path_cacc",
    /// Ploeg et al. 2011 CACC with a time gap; the predecessor's broadcast acceleration.
    Ploeg(PloegSpec) = "ploeg",
    /// Degraded CACC (Ploeg et al. 2015): Ploeg's CACC while the predecessor's broadcast is
    /// fresh, the predecessor's acceleration estimated from radar when it is not.
    DegradedCacc(DegradedCaccSpec) = "degraded_cacc",
    /// SUMO's own CC car-following model drives the vehicle (SUMO backend only).
    SumoCc(SumoCcSpec) = "sumo_cc",
}

impl LawSpec {
    /// The gains that can change live, with their values; empty for laws that cannot be retuned.
    pub fn tunable_gains(&self) -> Vec<(Gain, f64)> {
        let mut law = *self;
        let gains = law.law_mut().live_gains();
        gains.into_iter().map(|(g, x)| (g, *x)).collect()
    }

    /// The same law with `gain` set to `value`; None when the law has no such live gain.
    pub fn with_gain(&self, gain: Gain, value: f64) -> Option<Self> {
        let mut law = *self;
        let (_, slot) = law
            .law_mut()
            .live_gains()
            .into_iter()
            .find(|(g, _)| *g == gain)?;
        *slot = value;
        Some(law)
    }

    /// Whether the law runs inside the world (SUMO's CC model) rather than on board.
    pub fn in_world(&self) -> bool {
        matches!(self, LawSpec::SumoCc(_))
    }
}

/// A law's name, as traces and tables write it (`LawSpec::name`); read back, one of `NAMES`.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct LawName(&'static str);

impl LawName {
    /// The name of `law`.
    pub fn of(law: &LawSpec) -> Self {
        Self(law.name())
    }

    /// The law named `s`, if one is.
    pub fn parse(s: &str) -> Option<Self> {
        Self::NAMES.iter().find(|n| **n == s).copied().map(Self)
    }

    /// The name used in scenario files, traces and tables.
    pub fn as_str(self) -> &'static str {
        self.0
    }
}

/// As the `LawSpec` variant it names: `PathCacc` for path_cacc.
impl std::fmt::Debug for LawName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for word in self.0.split('_') {
            let mut chars = word.chars();
            if let Some(first) = chars.next() {
                write!(f, "{}{}", first.to_ascii_uppercase(), chars.as_str())?;
            }
        }
        Ok(())
    }
}

impl Serialize for LawName {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

impl<'de> Deserialize<'de> for LawName {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        Self::parse(&s).ok_or_else(|| serde::de::Error::unknown_variant(&s, Self::NAMES))
    }
}
