# Tests for densify land here.
