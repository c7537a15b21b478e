//! Command-line values of the core's named enums ([`Named`]): their names come from the enum's
//! one definition, so `--sampler`, `--model`, ... accept exactly what scene files accept.

use clap::builder::{PossibleValue, TypedValueParser};
use penumbra_core::names::Named;

/// A clap value parser for a [`Named`] enum (its names and aliases; `--help` lists the names).
#[derive(Clone)]
pub struct NamedParser<T>(std::marker::PhantomData<T>);

/// The parser of `T`'s values.
pub fn named<T: Named + Send + Sync>() -> NamedParser<T> {
    NamedParser(std::marker::PhantomData)
}

impl<T: Named + Send + Sync + Clone> TypedValueParser for NamedParser<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        let text = value.to_string_lossy();
        // The whole list for a comma-separated argument's element too.
        T::from_name(text.trim()).ok_or_else(|| {
            let mut e = clap::Error::new(clap::error::ErrorKind::InvalidValue).with_cmd(cmd);
            use clap::error::{ContextKind, ContextValue};
            if let Some(a) = arg {
                e.insert(ContextKind::InvalidArg, ContextValue::String(a.to_string()));
            }
            e.insert(
                ContextKind::InvalidValue,
                ContextValue::String(text.to_string()),
            );
            e.insert(
                ContextKind::ValidValue,
                ContextValue::Strings(T::ALL.iter().map(|v| v.name().to_string()).collect()),
            );
            e
        })
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(T::ALL.iter().map(|v| {
            let aliases = T::ALIASES
                .iter()
                .filter(|(_, a)| a == v)
                .map(|(name, _)| *name);
            PossibleValue::new(v.name()).aliases(aliases)
        })))
    }
}
