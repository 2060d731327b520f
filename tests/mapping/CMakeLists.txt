# Tests for mapping land here.
