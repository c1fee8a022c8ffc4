# SPDX-License-Identifier: Apache-2.0
"""plumb_report: the self-contained HTML report of a calibration (`plumb report`)."""
