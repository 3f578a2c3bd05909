# Chroma tests (see chroma_test.cc).
