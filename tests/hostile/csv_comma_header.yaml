# a recorded name with a comma: the CSV header is quoted (RFC 4180)
# expect: verdict
name: csv_comma_header
stop_time: 0.1
step: 0.01
components:
  ctrl: {fmu: fmus/sampled_pi.fmu}
record: ["ctrl.K[1,2]", "ctrl.u[1]"]
expect:
  - {metric: max_abs, signal: "ctrl.K[1,2]", below: 100, fit: "hostile corpus"}
