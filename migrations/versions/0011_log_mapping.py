"""studies.log_mapping: where each scored column is in the study's robot's own logs (ROS 2 bags, .mat files)

Studies made before have none (null), so they read bags and .mat files through the default mapping, the
layout `dogbo sim --log` writes; their CSV uploads are read as before.

Revision ID: 0011
Revises: 0010
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0011"
down_revision = "0010"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("studies") as batch:
        batch.add_column(sa.Column("log_mapping", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("studies") as batch:
        batch.drop_column("log_mapping")
