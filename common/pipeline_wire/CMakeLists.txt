# lodge_pipeline_wire: the lodge.v1 <-> pipeline struct conversions (segment jobs and results,
# global windows, keyframes, JobSpec <-> GenerateOptions) and the submit-time job checks, for
# the coordinator, the worker and the CLI. Kept out of lodge_transport so the wire layer depends on base, proto and ZeroMQ only. Namespace
# lodge::transport (the conversions' callers predate the split).
lodge_library(NAME pipeline_wire
  SOURCES segment_convert.cc keyframe_convert.cc job_spec_check.cc global_convert.cc
    job_spec_convert.cc
  PUBLIC_DEPS lodge::transport lodge::pipeline lodge::proto lodge::base)
