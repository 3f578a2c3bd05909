# One library per folder (lodge_<folder>, alias lodge::<folder>). Order follows the link graph.
add_subdirectory(base)       # status, npy, files, mmap, sha256, logging, ParallelFor, Clock
add_subdirectory(flags)      # durations, deprecated spellings: the flags of lodge and the daemons
add_subdirectory(random)     # counter-based noise generators (default Philox, parity ctrnorm-1)
add_subdirectory(bundle)     # safetensors bundle loader, model config, tensor-name table
add_subdirectory(convert)    # `lodge convert`: torch checkpoints -> bundles, random bundles
add_subdirectory(nn)         # ops -> layers -> the two LODGE networks (Eigen, fp32)
add_subdirectory(audio)      # decoding (libsndfile), resampling (resampy kaiser_best), FFT/STFT
add_subdirectory(chroma)     # CQT and chroma_cens (librosa 0.7.2)
add_subdirectory(beat)       # tempo estimate and the dynamic-programming beat tracker
add_subdirectory(features)   # the 35-dim music features
add_subdirectory(motion)     # rotations (pytorch3d 0.3.0), the motion format, skeleton, FK
add_subdirectory(motion_export)  # BVH/SMPL-X npz/joints export, video, job outputs (libzip)
add_subdirectory(diffusion)  # schedule, DDIM/DDPM samplers with hard/soft guidance
add_subdirectory(eval)       # dance metrics: FID_k/g, Div, BAS, PFC, foot skating (lodge eval)
add_subdirectory(pipeline)   # windows, key motions -> constraints, stitching (shared by all modes)
add_subdirectory(transport)  # ZeroMQ + protobuf framing (depends on base and proto only)
add_subdirectory(pipeline_wire)  # lodge.v1 <-> pipeline structs (coordinator, worker, CLI)
