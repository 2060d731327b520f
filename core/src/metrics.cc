// Placeholder: depth and trajectory metrics land here (issue 2, section 5).
#include "s2d/core/metrics.h"
