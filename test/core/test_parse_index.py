"""Property-based tests of the one sample-index parser, ``contract.parse_index``.

For any text it returns either the integer of 1 to 12 plain ASCII digits or −1 (``NO_INDEX``),
and it never raises: a second writer's frame_id can be anything.
"""

from __future__ import annotations

import re

from hypothesis import example, given, settings
from hypothesis import strategies as st

from barrel_ros.core.contract import MAX_INDEX_DIGITS, NO_INDEX, parse_index

FAST = settings(max_examples=150, deadline=None, database=None)
INDEX = re.compile(rf'[0-9]{{1,{MAX_INDEX_DIGITS}}}')

# Characters that look like or count as digits to Python but are not ASCII digits: superscripts
# (isdigit() is true, int() fails), Arabic-Indic and other decimal digits (int() reads them),
# fullwidth digits, and what int() tolerates around digits (signs, spaces, underscores).
LOOKALIKES = '0123456789²³¹٣۴߀०১੩૩୩௩౩೩൩๓໓༣၃０９ +-_\t\n\x00.e'
TEXTS = st.one_of(
    st.text(),
    st.text(alphabet=st.characters(exclude_categories=())),  # surrogates included
    st.text(alphabet=LOOKALIKES, max_size=16),
    st.from_regex(r'[0-9]{0,16}', fullmatch=True),
)


@settings(FAST, max_examples=400)
@given(TEXTS)
@example('')
@example('²')
@example('٣')
@example('１２')
@example('-1')
@example('+7')
@example(' 7')
@example('7\n')
@example('1_000')
@example('0' * MAX_INDEX_DIGITS)
@example('9' * MAX_INDEX_DIGITS)
@example('1' * (MAX_INDEX_DIGITS + 1))
@example('\ud800')
def test_any_text_gives_the_index_of_1_to_12_ascii_digits_or_minus_one(text: str) -> None:
    k = parse_index(text)
    if INDEX.fullmatch(text):
        assert k == int(text)
    else:
        assert k == NO_INDEX


@FAST
@given(st.integers(min_value=0, max_value=10**MAX_INDEX_DIGITS - 1))
@example(0)
@example(10**MAX_INDEX_DIGITS - 1)
def test_every_index_below_10_to_the_12_round_trips_through_its_text(k: int) -> None:
    assert parse_index(str(k)) == k


@FAST
@given(st.integers(min_value=10**MAX_INDEX_DIGITS, max_value=10**40))
def test_an_index_of_13_or_more_digits_is_not_an_index(k: int) -> None:
    assert parse_index(str(k)) == NO_INDEX


@FAST
@given(st.integers(min_value=-(10**15), max_value=-1))
def test_a_negative_number_is_not_an_index(k: int) -> None:
    assert parse_index(str(k)) == NO_INDEX
