"""audit_log.study_id and the indexes that make the study revision poll independent of history

Revision ID: 0007
Revises: 0006
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("audit_log") as batch:
        batch.add_column(sa.Column("study_id", sa.Integer(), nullable=True))
    # Existing history: a study's own entries, and its trials' entries.
    op.execute("UPDATE audit_log SET study_id = entity_id WHERE entity = 'study'")
    op.execute("UPDATE audit_log SET study_id = (SELECT trials.study_id FROM trials WHERE trials.id = "
               "audit_log.entity_id) WHERE entity = 'trial'")
    with op.batch_alter_table("audit_log") as batch:
        batch.create_index("ix_audit_log_study_id_id", ["study_id", "id"], unique=False)
    with op.batch_alter_table("trials") as batch:
        batch.create_index("ix_trials_study_id_preview_status", ["study_id", "preview_status"], unique=False)
    with op.batch_alter_table("grid_chunks") as batch:
        batch.create_index("ix_grid_chunks_grid_id_status", ["grid_id", "status"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("grid_chunks") as batch:
        batch.drop_index("ix_grid_chunks_grid_id_status")
    with op.batch_alter_table("trials") as batch:
        batch.drop_index("ix_trials_study_id_preview_status")
    with op.batch_alter_table("audit_log") as batch:
        batch.drop_index("ix_audit_log_study_id_id")
        batch.drop_column("study_id")
