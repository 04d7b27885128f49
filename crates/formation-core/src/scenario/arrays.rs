//! Fixed-size arrays read strictly: serde reads `[T; N]` from the first `N` elements of an
//! array and the TOML reader does not object to more, so `[1.0, 2.0, 77.0]` would be the
//! point `(1, 2)`. These read the whole array and refuse any other length.

use serde::de::{Deserialize, Deserializer, Error};

/// `[T; N]` from an array of exactly `N` elements.
pub(super) fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let v = Vec::<T>::deserialize(d)?;
    let len = v.len();
    v.try_into().map_err(|_| D::Error::invalid_length(len, &format!("an array of length {N}").as_str()))
}

/// One element read by [`exact`], so that a list's errors point at the element.
struct Exact<T, const N: usize>([T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Exact<T, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        exact(d).map(Exact)
    }
}

/// A list of `[T; N]`, each of exactly `N` elements.
pub(super) fn exact_each<'de, D, T, const N: usize>(d: D) -> Result<Vec<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Ok(Vec::<Exact<T, N>>::deserialize(d)?.into_iter().map(|e| e.0).collect())
}
