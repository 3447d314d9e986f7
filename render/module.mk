# SPDX-License-Identifier: MIT
# render/: the synthetic-video fixtures in tests/fixtures/ (render/fixtures.sh).

# Included before the top-level "all": keep it the default goal despite the rules below.
.DEFAULT_GOAL := all

.PHONY: fixtures render-fixtures-update
fixtures fixtures-update: render-fixtures-update
render-fixtures-update: $(BUILD)/mocap
	render/fixtures.sh update $(BUILD)/mocap
