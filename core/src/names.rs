//! Enums whose values each have one lowercase name, written once in the enum's definition
//! ([`named_enum!`]) and used everywhere a value is read or written as text: scene files (serde),
//! the command line, the settings recorded in PNGs and the bench's CSV.

/// An enum with a fixed set of named values ([`named_enum!`] implements it).
pub trait Named: Copy + PartialEq + Sized + 'static {
    /// What the enum is, for messages ("sampler", "light-transport model").
    const WHAT: &'static str;
    /// Every value, in the order the enum declares them.
    const ALL: &'static [Self];
    /// Other names accepted on input (an older name of a value, say); never written.
    const ALIASES: &'static [(&'static str, Self)] = &[];

    /// The value's name.
    fn name(self) -> &'static str;

    /// The value with this name (or alias).
    fn from_name(s: &str) -> Option<Self> {
        Self::ALL
            .iter()
            .copied()
            .find(|v| v.name() == s)
            .or_else(|| Self::ALIASES.iter().find(|(a, _)| *a == s).map(|(_, v)| *v))
    }

    /// The names of every value, comma-separated (for messages).
    fn name_list() -> String {
        Self::ALL
            .iter()
            .map(|v| v.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The error of parsing a [`Named`] value.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} \"{got}\" (expected one of: {expected})")]
pub struct UnknownName {
    /// What was parsed.
    pub what: &'static str,
    /// The text given.
    pub got: String,
    /// The names accepted.
    pub expected: String,
}

/// Defines a fieldless enum whose variants each carry one name: `Variant = "name"`. The enum
/// gets `Clone, Copy, Debug, PartialEq, Eq, Hash`, serde (the name, so TOML reads and writes
/// it), [`Named`], `Display` and `FromStr`.
#[macro_export]
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident : $what:literal {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal ),+ $(,)?
        }
        $(aliases { $( $alias:literal => $avariant:ident ),* $(,)? })?
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
        $vis enum $name {
            $( $(#[$vmeta])* #[serde(rename = $text)] $variant, )+
        }

        impl $crate::names::Named for $name {
            const WHAT: &'static str = $what;
            const ALL: &'static [Self] = &[$($name::$variant),+];
            $(const ALIASES: &'static [(&'static str, Self)] = &[$(($alias, $name::$avariant)),*];)?
            fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }
        }

        impl $name {
            /// Every value, in declaration order.
            pub const ALL: &'static [Self] = &[$($name::$variant),+];
            /// The value's name (as written in scene files and on the command line).
            pub fn name(self) -> &'static str {
                <$name as $crate::names::Named>::name(self)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::names::Named::name(*self))
            }
        }

        impl std::str::FromStr for $name {
            type Err = $crate::names::UnknownName;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                <$name as $crate::names::Named>::from_name(s).ok_or_else(|| {
                    $crate::names::UnknownName {
                        what: $what,
                        got: s.to_string(),
                        expected: <$name as $crate::names::Named>::name_list(),
                    }
                })
            }
        }
    };
}

#[cfg(test)]
mod tests {

    named_enum! {
        /// A test enum.
        #[derive(Default)]
        pub enum Fruit: "fruit" {
            #[default]
            Apple = "apple",
            BloodOrange = "blood-orange",
        }
        aliases { "orange" => BloodOrange }
    }

    #[test]
    fn names_round_trip_through_text_and_serde() {
        for &f in Fruit::ALL {
            assert_eq!(f.name().parse::<Fruit>(), Ok(f));
            assert_eq!(f.to_string(), f.name());
            #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
            struct Doc {
                f: Fruit,
            }
            let text = toml::to_string(&Doc { f }).expect("serializes");
            assert_eq!(text.trim(), format!("f = \"{}\"", f.name()));
            assert_eq!(toml::from_str::<Doc>(&text).expect("parses"), Doc { f });
        }
        assert_eq!("orange".parse::<Fruit>(), Ok(Fruit::BloodOrange));
        let e = "kiwi".parse::<Fruit>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown fruit \"kiwi\" (expected one of: apple, blood-orange)"
        );
        assert_eq!(Fruit::default(), Fruit::Apple);
    }
}
