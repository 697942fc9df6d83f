//! The enums a payload carries as `u32` codes (a status, a fault, a kind):
//! [`code_enum!`] declares one with its codes, `from_code` and the names
//! tables and JSON show, so that no conversion is written by hand and none
//! can miss a variant.

/// Declares a `#[repr(u32)]` enum whose variants have the codes and names
/// given (`Variant = code => "name",`), with `from_code(u32) ->
/// Option<Self>` (`None` for any other code) and `name()`.
macro_rules! code_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $($(#[$variant_meta:meta])* $variant:ident = $code:literal => $text:literal,)+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            $($(#[$variant_meta])* $variant = $code,)+
        }

        impl $name {
            /// The variant whose code is `code`, if any.
            pub fn from_code(code: u32) -> Option<Self> {
                match code {
                    $($code => Some(Self::$variant),)+
                    _ => None,
                }
            }

            /// A short, stable name for tables and JSON.
            pub const fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $text,)+
                }
            }
        }
    };
}
pub(crate) use code_enum;

#[cfg(test)]
mod tests {
    code_enum! {
        /// A test enum with a gap in its codes.
        pub enum Sample {
            /// Code 1.
            One = 1 => "one",
            /// Code 3.
            Three = 3 => "three",
        }
    }

    #[test]
    fn every_code_maps_back_to_its_variant_and_no_other_code_to_any() {
        for variant in [Sample::One, Sample::Three] {
            assert_eq!(Sample::from_code(variant as u32), Some(variant));
        }
        for code in [0, 2, 4, u32::MAX] {
            assert_eq!(Sample::from_code(code), None);
        }
        assert_eq!(Sample::One.name(), "one");
        assert_eq!(Sample::Three.name(), "three");
    }
}
