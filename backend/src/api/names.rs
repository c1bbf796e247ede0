//! Names of runs, maps and profiles: `[A-Za-z0-9_-]{1,64}`, nothing else.
//! A name is only ever a file name inside its folder, so `/`, `..` and
//! encoded tricks cannot reach outside it.

use super::error::ApiError;

pub fn check_name(what: &str, name: &str) -> Result<(), ApiError> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if ok {
        Ok(())
    } else {
        Err(ApiError::bad_request(format!(
            "{what} name {name:?} must match [A-Za-z0-9_-]{{1,64}}"
        ))
        .with_field(what))
    }
}

#[cfg(test)]
mod tests {
    use super::check_name;

    #[test]
    fn only_plain_names_pass() {
        assert!(check_name("run", "white_lake-s1-17").is_ok());
        for bad in ["", "..", "a/b", "a%2Fb", "a.json", &"x".repeat(65), "é"] {
            assert!(check_name("run", bad).is_err(), "{bad:?}");
        }
    }
}
