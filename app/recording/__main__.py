"""`python -m app.recording`: rebuild the sample recordings."""
from app.recording.samples import make_samples

make_samples()
