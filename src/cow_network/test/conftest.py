import pytest

from netdocs import small_doc


@pytest.fixture
def doc():
    return small_doc()
