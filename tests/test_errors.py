"""The helpers every error message uses: quote (shortened values), did_you_mean, misspelt, shorten_words."""

from __future__ import annotations

from brdfkit.errors import QUOTE_LIMIT, did_you_mean, misspelt, quote, shorten_words


def test_quote_shortens_a_long_value_and_says_how_long_it_was():
    assert quote("flip_ldr") == "'flip_ldr'"
    long = quote("x" * 200_000)
    assert len(long) <= QUOTE_LIMIT + 30 and long.endswith("... (200000 characters)") and long.startswith("'xxx")
    assert len(quote(list(range(10_000)))) <= QUOTE_LIMIT


def test_did_you_mean_suggests_only_a_close_name():
    assert did_you_mean("cornel-box", ["sphere-point", "cornell-box"]) == "; did you mean 'cornell-box'?"
    assert did_you_mean("--alpah", ["--alpha", "--exposure"]) == "; did you mean '--alpha'?"
    assert did_you_mean("GGX", ["ggx", "phong"]) == "; did you mean 'ggx'?"
    assert did_you_mean("teapot", ["sphere", "cube"]) == ""
    assert did_you_mean("x" * 200_000, ["x"]) == "" and did_you_mean(3, ["3"]) == ""


def test_misspelt_finds_the_typo_of_a_missing_key():
    assert misspelt("type", {"tye": "sphere", "radius": 1}) == "tye"
    assert misspelt("type", {"radius": 1, "name": "a"}) is None


def test_shorten_words_cuts_only_runs_longer_than_a_path_can_usefully_be():
    assert shorten_words("a.toml: no such file") == "a.toml: no such file"
    line = shorten_words(f"/tmp/{'y' * 200_000}.toml: no such file")
    assert len(line) < 400 and "(200011 characters)" in line and line.endswith("y.toml: no such file")
